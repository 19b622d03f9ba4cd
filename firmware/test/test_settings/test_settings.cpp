#include <gtest/gtest.h>

#include <cmath>
#include <cstring>
#include <string>

#include "settings.h"

namespace {
uint8_t storage_bytes[1024];
bool storage_broken;  // writes are lost, as on a worn EEPROM
uint8_t fake_read(uint16_t address) { return storage_bytes[address]; }
void fake_write(uint16_t address, uint8_t value) {
  if (!storage_broken) storage_bytes[address] = value;
}
const settings_storage storage = {fake_read, fake_write};

setting_key key(const char *name) { return settings_find(name, (uint8_t)strlen(name)); }

class Settings : public ::testing::Test {
 protected:
  void SetUp() override {
    memset(storage_bytes, 0xFF, sizeof(storage_bytes));
    storage_broken = false;
    settings_load_defaults();
  }
};
}  // namespace

TEST_F(Settings, DefaultsMatchTheProtocolTable) {
  struct {
    const char *name;
    float value;
  } expected[] = {{"L1", 105}, {"L2", 98}, {"L3", 150}, {"base_h", 70}, {"arm_x", 0}, {"arm_y", 0},
                  {"arm_yaw", 0}, {"pitch", 90}, {"grasp_z", 15}, {"hover_z", 60}, {"plate_x", 60},
                  {"plate_y", -150}, {"plate_z", 20}, {"speed", 90}, {"accel", 180}, {"grip_open", 60},
                  {"grip_closed", 0}, {"roll", 0}, {"pca_addr", 64}, {"base_ch", 0}, {"grip_ch", 5},
                  {"shoulder_us_deg", -11.11f}, {"base_us_deg", 11.11f}, {"elbow_zero", 1500},
                  {"wrist_min", 500}, {"roll_max", 2500}, {"base_lo", -90}, {"wrist_hi", 90}};
  for (const auto &e : expected) {
    setting_key k = key(e.name);
    ASSERT_NE(k, SETTING_NONE) << e.name;
    EXPECT_FLOAT_EQ(settings_get(k), e.value) << e.name;
    char name[SETTINGS_NAME_MAX];
    EXPECT_EQ(settings_name(k, name), strlen(e.name));
    EXPECT_STREQ(name, e.name);
  }
}

TEST_F(Settings, EveryServoHasItsFieldsInTableOrder) {
  const char *servos[] = {"base", "shoulder", "elbow", "wrist", "roll", "grip"};
  const char *fields[] = {"_ch", "_zero", "_us_deg", "_min", "_max"};
  for (int s = 0; s < SETTINGS_SERVOS; s++) {
    for (int f = 0; f < SERVO_FIELDS; f++) {
      std::string name = std::string(servos[s]) + fields[f];
      EXPECT_EQ(key(name.c_str()), settings_servo_key(s, (servo_field)f)) << name;
    }
  }
  EXPECT_EQ(key("elbow_lo"), settings_joint_low_key(2));
  EXPECT_EQ(key("wrist_hi"), settings_joint_high_key(3));
  EXPECT_EQ(key("home_elbow"), settings_home_key(2));
}

TEST_F(Settings, EveryNameIsTheTablesAndIsFound) {
#define SETTINGS_NAME_ENTRY(id, name, value, range, kind) name,
  const char *names[] = {SETTINGS_TABLE(SETTINGS_NAME_ENTRY)};
#undef SETTINGS_NAME_ENTRY
  ASSERT_EQ(sizeof(names) / sizeof(names[0]), (size_t)SETTINGS_COUNT);
  for (int k = 0; k < SETTINGS_COUNT; k++) {
    char name[SETTINGS_NAME_MAX];
    EXPECT_EQ(settings_name((setting_key)k, name), strlen(names[k])) << names[k];
    EXPECT_STREQ(name, names[k]);
    EXPECT_LT(strlen(names[k]), (size_t)SETTINGS_NAME_MAX);
    EXPECT_EQ(key(names[k]), (setting_key)k) << names[k];
  }
}

TEST_F(Settings, UnknownNamesAreNotFound) {
  EXPECT_EQ(key("l1"), SETTING_NONE);
  EXPECT_EQ(key("L"), SETTING_NONE);
  EXPECT_EQ(key("L12"), SETTING_NONE);
  EXPECT_EQ(key(""), SETTING_NONE);
}

TEST_F(Settings, CrcIsCcittFalse) {
  const char *check = "123456789";
  EXPECT_EQ(settings_crc16((const uint8_t *)check, 9, 0xFFFF), 0x29B1);
}

TEST_F(Settings, BlankStorageLoadsDefaults) {
  EXPECT_EQ(settings_load(&storage), SETTINGS_BLANK);
  EXPECT_FLOAT_EQ(settings_get(SETTING_L1), 105.0f);
}

TEST_F(Settings, SaveThenLoadRoundTrips) {
  settings_change changes[] = {{SETTING_L1, 110.5f}, {SETTING_ARM_X, -40.0f}};
  ASSERT_TRUE(settings_apply(changes, 2));
  ASSERT_TRUE(settings_save(&storage));
  settings_load_defaults();
  EXPECT_FLOAT_EQ(settings_get(SETTING_L1), 105.0f);
  EXPECT_EQ(settings_load(&storage), SETTINGS_FROM_STORAGE);
  EXPECT_FLOAT_EQ(settings_get(SETTING_L1), 110.5f);
  EXPECT_FLOAT_EQ(settings_get(SETTING_ARM_X), -40.0f);
  EXPECT_EQ(storage_bytes[SETTINGS_BLOCK_SIZE], 0xFF);  // nothing written past the block
}

TEST_F(Settings, EveryFlippedBitIsCaught) {
  ASSERT_TRUE(settings_save(&storage));
  for (int byte = 4; byte < SETTINGS_BLOCK_SIZE; byte++) {
    for (int bit = 0; bit < 8; bit++) {
      storage_bytes[byte] ^= (uint8_t)(1 << bit);
      EXPECT_EQ(settings_load(&storage), SETTINGS_BAD_CRC) << byte << ":" << bit;
      storage_bytes[byte] ^= (uint8_t)(1 << bit);
    }
  }
  EXPECT_EQ(settings_load(&storage), SETTINGS_FROM_STORAGE);
}

TEST_F(Settings, OtherVersionLoadsDefaults) {
  settings_change change = {SETTING_L2, 90.0f};
  ASSERT_TRUE(settings_apply(&change, 1));
  ASSERT_TRUE(settings_save(&storage));
  storage_bytes[2] = SETTINGS_VERSION + 1;
  EXPECT_EQ(settings_load(&storage), SETTINGS_OLD_VERSION);
  EXPECT_FLOAT_EQ(settings_get(SETTING_L2), 98.0f);
  storage_bytes[2] = SETTINGS_VERSION;
  storage_bytes[3] = SETTINGS_COUNT - 1;  // a block of another layout
  EXPECT_EQ(settings_load(&storage), SETTINGS_OLD_VERSION);
}

TEST_F(Settings, ValidCrcWithValueOutOfRangeLoadsDefaults) {
  ASSERT_TRUE(settings_save(&storage));
  // Rewrite L1 as 999.9 mm with a matching CRC, as a build with other ranges might have.
  int16_t bad = 9999;
  memcpy(&storage_bytes[4], &bad, 2);
  uint16_t crc = settings_crc16(storage_bytes, 4 + 2 * SETTINGS_COUNT, 0xFFFF);
  storage_bytes[4 + 2 * SETTINGS_COUNT] = (uint8_t)(crc >> 8);
  storage_bytes[5 + 2 * SETTINGS_COUNT] = (uint8_t)crc;
  EXPECT_EQ(settings_load(&storage), SETTINGS_OLD_VERSION);
  EXPECT_FLOAT_EQ(settings_get(SETTING_L1), 105.0f);
}

TEST_F(Settings, ValuesAreKeptInTheirUnit) {
  settings_change changes[] = {{SETTING_L1, 105.37f}, {SETTING_BASE_US_DEG, -9.876f}, {SETTING_ARM_X, -1999.96f}};
  ASSERT_TRUE(settings_apply(changes, 3));
  EXPECT_NEAR(settings_get(SETTING_L1), 105.4f, 1e-4);
  EXPECT_NEAR(settings_get(SETTING_BASE_US_DEG), -9.88f, 1e-4);
  EXPECT_NEAR(settings_get(SETTING_ARM_X), -2000.0f, 1e-3);
  EXPECT_EQ(settings_decimals(SETTING_L1), 1);
  EXPECT_EQ(settings_decimals(SETTING_BASE_US_DEG), 2);
  EXPECT_EQ(settings_decimals(SETTING_BASE_CH), 0);
}

TEST_F(Settings, EveryKeyHoldsItsWholeRange) {
  const float probes[] = {-2000, -180, -50, -1, 0, 1, 10, 127, 500, 2000, 2700, 3000};
  for (int k = 0; k < SETTINGS_COUNT; k++) {
    for (float v : probes) {
      settings_load_defaults();
      settings_change change = {(setting_key)k, v};
      if (settings_apply(&change, 1)) {
        EXPECT_NEAR(settings_get((setting_key)k), v, 1e-3) << k;
      }
    }
  }
}

TEST_F(Settings, LostWritesFailTheSave) {
  storage_broken = true;
  EXPECT_FALSE(settings_save(&storage));
}

TEST_F(Settings, ApplyIsAllOrNothing) {
  settings_change changes[] = {{SETTING_L1, 120.0f}, {SETTING_L2, 0.5f}};
  EXPECT_FALSE(settings_apply(changes, 2));
  EXPECT_FLOAT_EQ(settings_get(SETTING_L1), 105.0f);
  changes[1].value = 99.0f;
  EXPECT_TRUE(settings_apply(changes, 2));
  EXPECT_FLOAT_EQ(settings_get(SETTING_L1), 120.0f);
}

TEST_F(Settings, RangesAndKinds) {
  struct {
    setting_key key;
    float value;
    bool ok;
  } cases[] = {
      {SETTING_PCA_ADDR, 64.5f, false}, {SETTING_PCA_ADDR, 63, false},   {SETTING_PCA_ADDR, 0x41, true},
      {SETTING_SPEED, 0.0f, false},     {SETTING_SPEED, 360.0f, true},   {SETTING_ACCEL, 3001, false},
      {SETTING_BASE_US_DEG, 0.5f, false}, {SETTING_BASE_US_DEG, -0.5f, false},
      {SETTING_BASE_US_DEG, -9.5f, true}, {SETTING_BASE_CH, 16, false},  {SETTING_ARM_YAW, -180, true},
      {SETTING_ARM_YAW, 180.5f, false}, {SETTING_L3, NAN, false},         {SETTING_HOVER_Z, INFINITY, false},
  };
  for (const auto &c : cases) {
    settings_load_defaults();
    settings_change change = {c.key, c.value};
    EXPECT_EQ(settings_apply(&change, 1), c.ok) << (int)c.key << "=" << c.value;
  }
  settings_change unknown = {SETTING_NONE, 1.0f};
  EXPECT_FALSE(settings_apply(&unknown, 1));
}

TEST_F(Settings, ConsistencyAcrossKeys) {
  settings_change min_over_max = {SETTING_BASE_MIN, 2600};
  EXPECT_FALSE(settings_apply(&min_over_max, 1));
  settings_change both[] = {{SETTING_BASE_MAX, 2700}, {SETTING_BASE_MIN, 2600}};
  EXPECT_TRUE(settings_apply(both, 2));  // checked against the values after the change
  settings_change same_channel = {SETTING_GRIP_CH, 0};
  EXPECT_FALSE(settings_apply(&same_channel, 1));
  settings_change swap[] = {{SETTING_GRIP_CH, 0}, {SETTING_BASE_CH, 5}};
  EXPECT_TRUE(settings_apply(swap, 2));
  settings_change home_outside = {SETTING_ELBOW_HI, 50};  // home_elbow is 60
  EXPECT_FALSE(settings_apply(&home_outside, 1));
  settings_change low_over_high = {SETTING_WRIST_LO, 95};
  EXPECT_FALSE(settings_apply(&low_over_high, 1));
}
