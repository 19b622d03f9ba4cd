#include "settings.h"

#include <math.h>
#include <string.h>

#include "flashstr.h"

typedef struct {
  char name[16];
  float value;  // default
  int16_t low, high;
  uint8_t kind;
} setting_entry;

#define SETTINGS_TABLE_ENTRY(id, name, value, low, high, kind) {name, (float)(value), low, high, kind},
static const setting_entry setting_entries[SETTINGS_COUNT] FLASH_ATTR = {
    SETTINGS_TABLE(SETTINGS_TABLE_ENTRY)};
#undef SETTINGS_TABLE_ENTRY

static float setting_values[SETTINGS_COUNT];

static void read_entry(setting_key key, setting_entry *entry) {
  flash_copy(entry, &setting_entries[key], sizeof(*entry));
}

void settings_load_defaults(void) {
  for (uint8_t k = 0; k < SETTINGS_COUNT; k++) {
    setting_entry entry;
    read_entry((setting_key)k, &entry);
    setting_values[k] = entry.value;
  }
}

float settings_get(setting_key key) {
  if ((unsigned)key >= SETTINGS_COUNT) return 0.0f;
  return setting_values[key];
}

setting_key settings_find(const char *name, uint8_t length) {
  for (uint8_t k = 0; k < SETTINGS_COUNT; k++) {
    if (flash_equals(name, length, setting_entries[k].name)) return (setting_key)k;
  }
  return SETTING_NONE;
}

const char *settings_name(setting_key key) { return setting_entries[key].name; }

uint8_t settings_decimals(setting_key key) {
  setting_entry entry;
  read_entry(key, &entry);
  return entry.kind == SETTING_INTEGER ? 0 : 2;
}

static bool value_in_range(setting_key key, float value) {
  setting_entry entry;
  read_entry(key, &entry);
  if (!(value >= entry.low && value <= entry.high)) return false;  // NaN fails too
  if (entry.kind == SETTING_INTEGER && floorf(value) != value) return false;
  if (entry.kind == SETTING_RATE && fabsf(value) < 1.0f) return false;
  return true;
}

// The value a key would have after the changes.
static float value_after(setting_key key, const settings_change *changes, uint8_t count,
                         const float *values) {
  float value = values[key];
  for (uint8_t i = 0; i < count; i++) {
    if (changes[i].key == key) value = changes[i].value;
  }
  return value;
}

static bool consistent(const settings_change *changes, uint8_t count, const float *values) {
  for (uint8_t servo = 0; servo < SETTINGS_SERVOS; servo++) {
    float low = value_after(settings_servo_key(servo, SERVO_MIN), changes, count, values);
    float high = value_after(settings_servo_key(servo, SERVO_MAX), changes, count, values);
    if (!(low < high)) return false;
    float channel = value_after(settings_servo_key(servo, SERVO_CH), changes, count, values);
    for (uint8_t other = 0; other < servo; other++) {
      if (value_after(settings_servo_key(other, SERVO_CH), changes, count, values) == channel) {
        return false;
      }
    }
  }
  for (uint8_t joint = 0; joint < SETTINGS_JOINTS; joint++) {
    float low = value_after(settings_joint_low_key(joint), changes, count, values);
    float high = value_after(settings_joint_high_key(joint), changes, count, values);
    float home = value_after(settings_home_key(joint), changes, count, values);
    if (!(low < high) || home < low || home > high) return false;
  }
  return true;
}

bool settings_apply(const settings_change *changes, uint8_t count) {
  for (uint8_t i = 0; i < count; i++) {
    if ((unsigned)changes[i].key >= SETTINGS_COUNT) return false;
    if (!value_in_range(changes[i].key, changes[i].value)) return false;
  }
  if (!consistent(changes, count, setting_values)) return false;
  for (uint8_t i = 0; i < count; i++) setting_values[changes[i].key] = changes[i].value;
  return true;
}

uint16_t settings_crc16(const uint8_t *bytes, uint16_t length, uint16_t crc) {
  for (uint16_t i = 0; i < length; i++) {
    crc ^= (uint16_t)((uint16_t)bytes[i] << 8);
    for (uint8_t bit = 0; bit < 8; bit++) {
      crc = (crc & 0x8000u) ? (uint16_t)((crc << 1) ^ 0x1021u) : (uint16_t)(crc << 1);
    }
  }
  return crc;
}

#define CRC_START 0xFFFFu
#define HEADER_SIZE 4
static const uint8_t block_magic[2] = {'H', 'P'};

static void header_bytes(uint8_t header[HEADER_SIZE]) {
  header[0] = block_magic[0];
  header[1] = block_magic[1];
  header[2] = SETTINGS_VERSION;
  header[3] = SETTINGS_COUNT;
}

static void value_bytes(float value, uint8_t bytes[4]) {
  uint32_t bits;
  memcpy(&bits, &value, sizeof(bits));
  for (uint8_t i = 0; i < 4; i++) bytes[i] = (uint8_t)(bits >> (8 * i));
}

static float bytes_value(const uint8_t bytes[4]) {
  uint32_t bits = 0;
  for (uint8_t i = 0; i < 4; i++) bits |= (uint32_t)bytes[i] << (8 * i);
  float value;
  memcpy(&value, &bits, sizeof(value));
  return value;
}

settings_origin settings_load(const settings_storage *storage) {
  settings_load_defaults();
  uint8_t header[HEADER_SIZE];
  for (uint8_t i = 0; i < HEADER_SIZE; i++) header[i] = storage->read(SETTINGS_ADDRESS + i);
  if (header[0] != block_magic[0] || header[1] != block_magic[1]) return SETTINGS_BLANK;
  // An older block has another length: its CRC sits elsewhere, so check the version first.
  if (header[2] != SETTINGS_VERSION || header[3] != SETTINGS_COUNT) return SETTINGS_OLD_VERSION;

  float loaded[SETTINGS_COUNT];
  uint16_t crc = settings_crc16(header, HEADER_SIZE, CRC_START);
  uint16_t address = SETTINGS_ADDRESS + HEADER_SIZE;
  for (uint8_t k = 0; k < SETTINGS_COUNT; k++) {
    uint8_t bytes[4];
    for (uint8_t i = 0; i < 4; i++) bytes[i] = storage->read(address++);
    crc = settings_crc16(bytes, 4, crc);
    loaded[k] = bytes_value(bytes);
  }
  uint16_t stored = (uint16_t)((uint16_t)storage->read(address) << 8 | storage->read(address + 1));
  if (stored != crc) return SETTINGS_BAD_CRC;

  for (uint8_t k = 0; k < SETTINGS_COUNT; k++) {
    if (!value_in_range((setting_key)k, loaded[k])) return SETTINGS_OLD_VERSION;
  }
  if (!consistent(NULL, 0, loaded)) return SETTINGS_OLD_VERSION;
  memcpy(setting_values, loaded, sizeof(setting_values));
  return SETTINGS_FROM_STORAGE;
}

bool settings_save(const settings_storage *storage) {
  uint8_t header[HEADER_SIZE];
  header_bytes(header);
  uint16_t crc = settings_crc16(header, HEADER_SIZE, CRC_START);
  uint16_t address = SETTINGS_ADDRESS;
  for (uint8_t i = 0; i < HEADER_SIZE; i++) storage->write(address++, header[i]);
  for (uint8_t k = 0; k < SETTINGS_COUNT; k++) {
    uint8_t bytes[4];
    value_bytes(setting_values[k], bytes);
    crc = settings_crc16(bytes, 4, crc);
    for (uint8_t i = 0; i < 4; i++) storage->write(address++, bytes[i]);
  }
  storage->write(address, (uint8_t)(crc >> 8));
  storage->write(address + 1, (uint8_t)crc);

  // Read back: a worn or write-protected EEPROM must not be reported as saved.
  uint8_t check[HEADER_SIZE];
  for (uint8_t i = 0; i < HEADER_SIZE; i++) check[i] = storage->read(SETTINGS_ADDRESS + i);
  uint16_t read_crc = settings_crc16(check, HEADER_SIZE, CRC_START);
  address = SETTINGS_ADDRESS + HEADER_SIZE;
  for (uint8_t k = 0; k < SETTINGS_COUNT; k++) {
    uint8_t bytes[4];
    for (uint8_t i = 0; i < 4; i++) bytes[i] = storage->read(address++);
    read_crc = settings_crc16(bytes, 4, read_crc);
  }
  uint16_t stored = (uint16_t)((uint16_t)storage->read(address) << 8 | storage->read(address + 1));
  return memcmp(check, header, HEADER_SIZE) == 0 && read_crc == crc && stored == crc;
}
