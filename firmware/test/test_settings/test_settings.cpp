#include <gtest/gtest.h>

#include <cmath>
#include <cstring>
#include <string>

#include "settings.h"

namespace {
uint8_t storage_bytes[1024];
bool storage_broken;  // writes are lost, as on a worn EEPROM
// A power cut: after this many more byte writes, the next one leaves `torn_byte` (when
// >= 0) and every later one is lost. -1: no cut.
long writes_until_cut = -1;
int torn_byte = -1;
uint8_t fake_read(uint16_t address) { return storage_bytes[address]; }
void fake_write(uint16_t address, uint8_t value) {
  if (storage_broken) return;
  if (writes_until_cut == 0) {
    if (torn_byte >= 0) storage_bytes[address] = (uint8_t)torn_byte;
    torn_byte = -1;
    return;
  }
  if (writes_until_cut > 0) writes_until_cut--;
  storage_bytes[address] = value;
}
const settings_storage storage = {fake_read, fake_write};
const uint16_t SLOT0 = SETTINGS_ADDRESS;
const uint16_t SLOT1 = SETTINGS_ADDRESS + SETTINGS_SLOT_BYTES;

// Rewrites a slot's CRC to match its bytes, as a firmware with another table would have.
void seal_slot(uint16_t base) {
  uint16_t crc = settings_crc16(&storage_bytes[base], SETTINGS_SLOT_BYTES - 2, 0xFFFF);
  storage_bytes[base + SETTINGS_SLOT_BYTES - 2] = (uint8_t)(crc >> 8);
  storage_bytes[base + SETTINGS_SLOT_BYTES - 1] = (uint8_t)crc;
}

uint16_t slot_sequence(uint16_t base) { return (uint16_t)(storage_bytes[base + 4] | storage_bytes[base + 5] << 8); }

setting_key key(const char *name) { return settings_find(name, (uint8_t)strlen(name)); }

class Settings : public ::testing::Test {
 protected:
  void SetUp() override {
    memset(storage_bytes, 0xFF, sizeof(storage_bytes));
    storage_broken = false;
    writes_until_cut = -1;
    torn_byte = -1;
    settings_load_defaults();
    settings_load(&storage);  // a boot from the erased storage: the first save goes to slot 0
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
  EXPECT_EQ(settings_slot(), SETTINGS_SLOTS);
  EXPECT_FLOAT_EQ(settings_get(SETTING_L1), 105.0f);
}

TEST_F(Settings, SaveThenLoadRoundTrips) {
  settings_change changes[] = {{SETTING_L1, 110.5f}, {SETTING_ARM_X, -40.0f}};
  ASSERT_TRUE(settings_apply(changes, 2));
  ASSERT_TRUE(settings_save(&storage));
  EXPECT_EQ(settings_slot(), 0);
  settings_load_defaults();
  EXPECT_FLOAT_EQ(settings_get(SETTING_L1), 105.0f);
  EXPECT_EQ(settings_load(&storage), SETTINGS_FROM_STORAGE);
  EXPECT_EQ(settings_slot(), 0);
  EXPECT_FLOAT_EQ(settings_get(SETTING_L1), 110.5f);
  EXPECT_FLOAT_EQ(settings_get(SETTING_ARM_X), -40.0f);
  EXPECT_EQ(storage_bytes[0], 'H');
  EXPECT_EQ(storage_bytes[1], 'S');
  EXPECT_EQ(storage_bytes[2], SETTINGS_VERSION);
  EXPECT_EQ(storage_bytes[3], SETTINGS_COUNT);
  int16_t l1 = (int16_t)(storage_bytes[SETTINGS_SLOT_HEADER] | storage_bytes[SETTINGS_SLOT_HEADER + 1] << 8);
  EXPECT_EQ(l1, 1105);  // little-endian tenths
  for (int i = SETTINGS_SLOT_BYTES; i < (int)sizeof(storage_bytes); i++)
    ASSERT_EQ(storage_bytes[i], 0xFF) << i;  // slot 1 untouched
}

TEST_F(Settings, SavesAlternateSlotsAndBootTakesTheNewest) {
  for (int save = 0; save < 5; save++) {
    settings_change change = {SETTING_L1, 100.0f + save};
    ASSERT_TRUE(settings_apply(&change, 1));
    ASSERT_TRUE(settings_save(&storage));
    EXPECT_EQ(settings_slot(), save % 2);
    settings_load_defaults();
    ASSERT_EQ(settings_load(&storage), SETTINGS_FROM_STORAGE);
    EXPECT_EQ(settings_slot(), save % 2) << save;
    EXPECT_FLOAT_EQ(settings_get(SETTING_L1), 100.0f + save);
  }
  EXPECT_EQ(slot_sequence(SLOT0), 5);
  EXPECT_EQ(slot_sequence(SLOT1), 4);
  for (int i = 2 * SETTINGS_SLOT_BYTES; i < (int)sizeof(storage_bytes); i++)
    ASSERT_EQ(storage_bytes[i], 0xFF) << i;  // nothing written past the two slots
}

TEST_F(Settings, TheSequenceWrapsAround) {
  settings_change change = {SETTING_L2, 90.0f};
  ASSERT_TRUE(settings_apply(&change, 1));
  ASSERT_TRUE(settings_save(&storage));  // slot 0
  change.value = 91.0f;
  ASSERT_TRUE(settings_apply(&change, 1));
  ASSERT_TRUE(settings_save(&storage));  // slot 1
  // Slot 0 at 0xFFFF, slot 1 at 0x0000: slot 1 is the newer one.
  storage_bytes[SLOT0 + 4] = 0xFF;
  storage_bytes[SLOT0 + 5] = 0xFF;
  seal_slot(SLOT0);
  storage_bytes[SLOT1 + 4] = 0x00;
  storage_bytes[SLOT1 + 5] = 0x00;
  seal_slot(SLOT1);
  ASSERT_EQ(settings_load(&storage), SETTINGS_FROM_STORAGE);
  EXPECT_EQ(settings_slot(), 1);
  EXPECT_FLOAT_EQ(settings_get(SETTING_L2), 91.0f);
  ASSERT_TRUE(settings_save(&storage));
  EXPECT_EQ(slot_sequence(SLOT0), 1);
  ASSERT_EQ(settings_load(&storage), SETTINGS_FROM_STORAGE);
  EXPECT_EQ(settings_slot(), 0);
}

// A power cut at every byte of a save, into either slot, both as a write that never
// happened and as a byte left half-programmed: the next boot has the settings before it.
TEST_F(Settings, APowerCutAtAnyByteOfASaveKeepsThePreviousSettings) {
  const int torn_values[] = {-1, 0x00, 0xA5};
  for (int target = 0; target < SETTINGS_SLOTS; target++) {
    memset(storage_bytes, 0xFF, sizeof(storage_bytes));
    settings_load_defaults();
    settings_load(&storage);
    // Saves before the cut: the one into the target slot is older, the other slot newest.
    const int saves_before = target == 0 ? 2 : 1;
    for (int save = 0; save < saves_before; save++) {
      settings_change change = {SETTING_HOVER_Z, 40.0f + save};
      ASSERT_TRUE(settings_apply(&change, 1));
      ASSERT_TRUE(settings_save(&storage));
    }
    const float previous = 40.0f + saves_before - 1;
    uint8_t before[sizeof(storage_bytes)];
    memcpy(before, storage_bytes, sizeof(before));
    for (int torn : torn_values) {
      for (long cut = 0; cut <= SETTINGS_SLOT_BYTES; cut++) {
        memcpy(storage_bytes, before, sizeof(before));
        ASSERT_EQ(settings_load(&storage), SETTINGS_FROM_STORAGE);
        ASSERT_EQ(settings_slot(), 1 - target);
        settings_change changes[] = {{SETTING_HOVER_Z, 75.5f}, {SETTING_L3, 140.0f}, {SETTING_BASE_ZERO, 1400.0f}};
        ASSERT_TRUE(settings_apply(changes, 3));
        writes_until_cut = cut;
        torn_byte = torn;
        bool saved = settings_save(&storage);
        writes_until_cut = -1;
        settings_load_defaults();
        settings_origin origin = settings_load(&storage);
        ASSERT_EQ(origin, SETTINGS_FROM_STORAGE) << target << " " << cut << " " << torn;
        if (cut < SETTINGS_SLOT_BYTES) {
          EXPECT_FALSE(saved) << cut;
          ASSERT_EQ(settings_slot(), 1 - target) << cut;
          EXPECT_FLOAT_EQ(settings_get(SETTING_HOVER_Z), previous) << target << " " << cut << " " << torn;
          EXPECT_FLOAT_EQ(settings_get(SETTING_L3), 150.0f);
        } else {  // every byte written: the save is complete
          EXPECT_TRUE(saved);
          ASSERT_EQ(settings_slot(), target);
          EXPECT_FLOAT_EQ(settings_get(SETTING_HOVER_Z), 75.5f);
        }
      }
    }
  }
}

TEST_F(Settings, ASaveCutShortIsRetriedIntoTheSameSlot) {
  ASSERT_TRUE(settings_save(&storage));  // slot 0
  settings_change change = {SETTING_L1, 120.0f};
  ASSERT_TRUE(settings_apply(&change, 1));
  storage_broken = true;
  EXPECT_FALSE(settings_save(&storage));
  storage_broken = false;
  EXPECT_EQ(settings_slot(), 0);
  ASSERT_TRUE(settings_save(&storage));
  EXPECT_EQ(settings_slot(), 1);
  settings_load_defaults();
  ASSERT_EQ(settings_load(&storage), SETTINGS_FROM_STORAGE);
  EXPECT_FLOAT_EQ(settings_get(SETTING_L1), 120.0f);
}

TEST_F(Settings, EveryFlippedBitIsCaught) {
  ASSERT_TRUE(settings_save(&storage));
  for (int byte = 0; byte < SETTINGS_SLOT_BYTES; byte++) {
    for (int bit = 0; bit < 8; bit++) {
      storage_bytes[byte] ^= (uint8_t)(1 << bit);
      // The CRC comes first: a flipped magic, version or count byte is bad_crc too.
      ASSERT_EQ(settings_load(&storage), SETTINGS_BAD_CRC) << byte << ":" << bit;
      storage_bytes[byte] ^= (uint8_t)(1 << bit);
    }
  }
  EXPECT_EQ(settings_load(&storage), SETTINGS_FROM_STORAGE);
}

TEST_F(Settings, BootReasonsRankWhatTheSlotsHold) {
  ASSERT_TRUE(settings_save(&storage));  // slot 0 valid, slot 1 erased
  storage_bytes[SLOT0 + 10] ^= 1;
  EXPECT_EQ(settings_load(&storage), SETTINGS_BAD_CRC);  // over an erased slot
  memset(&storage_bytes[SLOT1], 0x00, SETTINGS_SLOT_BYTES);
  EXPECT_EQ(settings_load(&storage), SETTINGS_BAD_CRC);  // two unreadable slots
  seal_slot(SLOT1);                                      // a valid slot of zeros: another layout
  EXPECT_EQ(settings_load(&storage), SETTINGS_OLD_VERSION);
  EXPECT_EQ(settings_slot(), SETTINGS_SLOTS);
}

TEST_F(Settings, OtherVersionLoadsDefaults) {
  settings_change change = {SETTING_L2, 90.0f};
  ASSERT_TRUE(settings_apply(&change, 1));
  ASSERT_TRUE(settings_save(&storage));
  storage_bytes[2] = SETTINGS_VERSION + 1;
  seal_slot(SLOT0);
  EXPECT_EQ(settings_load(&storage), SETTINGS_OLD_VERSION);
  EXPECT_FLOAT_EQ(settings_get(SETTING_L2), 98.0f);
  storage_bytes[2] = SETTINGS_VERSION;
  storage_bytes[3] = SETTINGS_COUNT + 1;  // a slot of a longer table: a later firmware's
  seal_slot(SLOT0);
  EXPECT_EQ(settings_load(&storage), SETTINGS_OLD_VERSION);
  storage_bytes[2] = 0x7E;  // without the CRC rewritten: bad_crc, whatever the version says
  EXPECT_EQ(settings_load(&storage), SETTINGS_BAD_CRC);
}

TEST_F(Settings, SlotSavedBeforeTheLastKeyLoadsWithThatKeyAtItsDefault) {
  settings_change changes[] = {{SETTING_L2, 90.0f}, {SETTING_IK, 1.0f}};
  ASSERT_TRUE(settings_apply(changes, 2));
  ASSERT_TRUE(settings_save(&storage));
  // The slot as the table before `ik` wrote it: one value fewer, 0xFF where ik is now.
  storage_bytes[SLOT0 + 3] = SETTINGS_COUNT - 1;
  storage_bytes[SLOT0 + SETTINGS_SLOT_HEADER + 2 * SETTING_IK] = 0xFF;
  storage_bytes[SLOT0 + SETTINGS_SLOT_HEADER + 2 * SETTING_IK + 1] = 0xFF;
  seal_slot(SLOT0);
  settings_load_defaults();
  EXPECT_EQ(settings_load(&storage), SETTINGS_FROM_STORAGE);
  EXPECT_FLOAT_EQ(settings_get(SETTING_L2), 90.0f);
  EXPECT_FLOAT_EQ(settings_get(SETTING_IK), 0.0f);
  // The next save writes the whole table.
  ASSERT_TRUE(settings_save(&storage));
  EXPECT_EQ(storage_bytes[SLOT1 + 3], SETTINGS_COUNT);
}

TEST_F(Settings, ValidCrcWithValueOutOfRangeIsBadValues) {
  ASSERT_TRUE(settings_save(&storage));
  // L1 as 999.9 mm with a matching CRC, as a build with other ranges might have written.
  storage_bytes[SLOT0 + SETTINGS_SLOT_HEADER] = 9999 & 0xFF;
  storage_bytes[SLOT0 + SETTINGS_SLOT_HEADER + 1] = 9999 >> 8;
  seal_slot(SLOT0);
  EXPECT_EQ(settings_load(&storage), SETTINGS_BAD_VALUES);
  EXPECT_FLOAT_EQ(settings_get(SETTING_L1), 105.0f);
  // Values in range that fail together (a servo's min above its max) are bad values too.
  storage_bytes[SLOT0 + SETTINGS_SLOT_HEADER] = 1050 & 0xFF;
  storage_bytes[SLOT0 + SETTINGS_SLOT_HEADER + 1] = 1050 >> 8;
  uint16_t min_at = SLOT0 + SETTINGS_SLOT_HEADER + 2 * settings_servo_key(0, SERVO_MIN);
  storage_bytes[min_at] = 2600 & 0xFF;
  storage_bytes[min_at + 1] = 2600 >> 8;
  seal_slot(SLOT0);
  EXPECT_EQ(settings_load(&storage), SETTINGS_BAD_VALUES);
  EXPECT_FLOAT_EQ(settings_get(settings_servo_key(0, SERVO_MIN)), 500.0f);
}

TEST_F(Settings, ANewerSlotWithBadValuesFallsBackToTheOlderOne) {
  settings_change change = {SETTING_L1, 111.0f};
  ASSERT_TRUE(settings_apply(&change, 1));
  ASSERT_TRUE(settings_save(&storage));  // slot 0, sequence 1
  change.value = 112.0f;
  ASSERT_TRUE(settings_apply(&change, 1));
  ASSERT_TRUE(settings_save(&storage));  // slot 1, sequence 2
  storage_bytes[SLOT1 + SETTINGS_SLOT_HEADER] = 0xFF;
  storage_bytes[SLOT1 + SETTINGS_SLOT_HEADER + 1] = 0x7F;
  seal_slot(SLOT1);
  ASSERT_EQ(settings_load(&storage), SETTINGS_FROM_STORAGE);
  EXPECT_EQ(settings_slot(), 0);
  EXPECT_FLOAT_EQ(settings_get(SETTING_L1), 111.0f);
  ASSERT_TRUE(settings_save(&storage));  // over the bad slot, newer than both
  EXPECT_EQ(slot_sequence(SLOT1), 3);
}

// The block of the firmware before slots: 'H' 'P' 1 count, values, CRC right after them.
void write_legacy_block(uint8_t count) {
  uint16_t at = SETTINGS_ADDRESS;
  storage_bytes[at++] = 'H';
  storage_bytes[at++] = 'P';
  storage_bytes[at++] = 1;  // its version
  storage_bytes[at++] = count;
  for (uint8_t k = 0; k < count; k++, at += 2) {
    storage_bytes[at] = (uint8_t)(k + 1);
    storage_bytes[at + 1] = 0;
  }
  uint16_t crc = settings_crc16(&storage_bytes[SETTINGS_ADDRESS], (uint16_t)(at - SETTINGS_ADDRESS), 0xFFFF);
  storage_bytes[at] = (uint8_t)(crc >> 8);
  storage_bytes[at + 1] = (uint8_t)crc;
}

// Not a slot: its CRC is not at a slot's end. The first save leaves it for the erased slot.
TEST_F(Settings, ASingleCopyBlockIsBadCrcAndTheFirstSaveKeepsIt) {
  write_legacy_block(61);
  ASSERT_EQ(settings_load(&storage), SETTINGS_BAD_CRC);
  EXPECT_FLOAT_EQ(settings_get(SETTING_L1), 105.0f);
  uint8_t legacy[SETTINGS_SLOT_BYTES];
  memcpy(legacy, storage_bytes, sizeof(legacy));
  settings_change change = {SETTING_L1, 123.0f};
  ASSERT_TRUE(settings_apply(&change, 1));
  ASSERT_TRUE(settings_save(&storage));
  EXPECT_EQ(settings_slot(), 1);  // the erased slot, not the old block
  EXPECT_EQ(memcmp(legacy, storage_bytes, sizeof(legacy)), 0);
  settings_load_defaults();
  ASSERT_EQ(settings_load(&storage), SETTINGS_FROM_STORAGE);
  EXPECT_FLOAT_EQ(settings_get(SETTING_L1), 123.0f);
  ASSERT_TRUE(settings_save(&storage));  // the second save replaces the old block
  ASSERT_EQ(settings_load(&storage), SETTINGS_FROM_STORAGE);
  EXPECT_EQ(settings_slot(), 0);
  storage_bytes[SLOT0 + 1] = 'P';  // slot 0 damaged: slot 1 still holds the settings before
  EXPECT_EQ(settings_load(&storage), SETTINGS_FROM_STORAGE);
  EXPECT_EQ(settings_slot(), 1);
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
