#include "settings.h"

#include <math.h>
#include <string.h>

#include "flashstr.h"

// The table in flash, compactly: the names one after the other, and per key its default
// (an int16, hundredths for rates) and its kind and range packed in one byte.
#define SETTINGS_NAME_ENTRY(id, name, value, range, kind) name "\0"
static const char setting_names[] FLASH_ATTR = SETTINGS_TABLE(SETTINGS_NAME_ENTRY);
#undef SETTINGS_NAME_ENTRY

#define SETTINGS_RANGE_ENUM(name, low, high) RANGE_##name,
typedef enum : uint8_t { SETTINGS_RANGES(SETTINGS_RANGE_ENUM) RANGE_COUNT } setting_range;
#undef SETTINGS_RANGE_ENUM
#define SETTINGS_RANGE_ENTRY(name, low, high) {low, high},
static const int16_t range_bounds[RANGE_COUNT][2] FLASH_ATTR = {SETTINGS_RANGES(SETTINGS_RANGE_ENTRY)};
#undef SETTINGS_RANGE_ENTRY

typedef struct {
  int16_t value;
  uint8_t kind_range;  // kind << 4 | range
} setting_entry;

#define SETTINGS_TABLE_ENTRY(id, name, value, range, kind) {value, (kind) << 4 | RANGE_##range},
static const setting_entry setting_entries[SETTINGS_COUNT] FLASH_ATTR = {
    SETTINGS_TABLE(SETTINGS_TABLE_ENTRY)};
#undef SETTINGS_TABLE_ENTRY

// Values in RAM as int16 to halve their footprint: tenths for real values (0.1 mm,
// 0.1 deg), hundredths for rates (0.01 µs/deg), whole units for integers.
static int16_t setting_values[SETTINGS_COUNT];

// Out of line: LTO copies it into every caller otherwise.
__attribute__((noinline)) static void read_entry(setting_key key, setting_entry *entry) {
  flash_copy(entry, &setting_entries[key], sizeof(*entry));
}

static uint8_t kind_of(const setting_entry *entry) { return entry->kind_range >> 4; }

// Out of line: LTO copies it into every caller otherwise.
__attribute__((noinline)) static float unit_of(uint8_t kind) {
  return kind == SETTING_RATE ? 0.01f : kind == SETTING_REAL ? 0.1f : 1.0f;
}

static uint8_t key_kind(setting_key key) {
  setting_entry entry;
  read_entry(key, &entry);
  return kind_of(&entry);
}

// Out of line: LTO copies it into every caller otherwise.
__attribute__((noinline)) static float decode(setting_key key, int16_t raw) {
  return raw * unit_of(key_kind(key));
}

static int16_t encode(setting_key key, float value) {
  float units = value / unit_of(key_kind(key));
  return (int16_t)(units < 0.0f ? units - 0.5f : units + 0.5f);
}

void settings_load_defaults(void) {
  for (uint8_t k = 0; k < SETTINGS_COUNT; k++) {
    setting_entry entry;
    read_entry((setting_key)k, &entry);
    // Defaults are whole units, rates hundredths: the table's int16 as stored.
    setting_values[k] = kind_of(&entry) == SETTING_REAL ? (int16_t)(entry.value * 10) : entry.value;
  }
}

float settings_get(setting_key key) {
  if ((unsigned)key >= SETTINGS_COUNT) return 0.0f;
  return decode(key, setting_values[key]);
}

const char *settings_name(setting_key key) {
  const char *name = setting_names;
  for (uint8_t k = 0; k < key; k++) {
    while (flash_char(name) != '\0') name++;
    name++;
  }
  return name;
}

setting_key settings_find(const char *text, uint8_t length) {
  const char *name = setting_names;
  for (uint8_t k = 0; k < SETTINGS_COUNT; k++) {
    if (flash_equals(text, length, name)) return (setting_key)k;
    while (flash_char(name) != '\0') name++;
    name++;
  }
  return SETTING_NONE;
}

uint8_t settings_decimals(setting_key key) {
  setting_entry entry;
  read_entry(key, &entry);
  return kind_of(&entry) == SETTING_INTEGER ? 0 : kind_of(&entry) == SETTING_REAL ? 1 : 2;
}

static bool value_in_range(setting_key key, float value) {
  setting_entry entry;
  read_entry(key, &entry);
  int16_t bounds[2];
  flash_copy(bounds, range_bounds[entry.kind_range & 0x0F], sizeof(bounds));
  if (!(value >= bounds[0] && value <= bounds[1])) return false;  // NaN fails too
  // In range, so the int16 holds it: whole when the round trip keeps it.
  if (kind_of(&entry) == SETTING_INTEGER && (float)(int16_t)value != value) return false;
  if (kind_of(&entry) == SETTING_RATE && fabsf(value) < 1.0f) return false;
  return true;
}

// Raw values compare like the values: a servo's min and max share their unit, and so
// do a joint's limits and its home angle.
static bool consistent(const int16_t *values) {
  for (uint8_t servo = 0; servo < SETTINGS_SERVOS; servo++) {
    if (values[settings_servo_key(servo, SERVO_MIN)] >= values[settings_servo_key(servo, SERVO_MAX)]) {
      return false;
    }
    for (uint8_t other = 0; other < servo; other++) {
      if (values[settings_servo_key(other, SERVO_CH)] == values[settings_servo_key(servo, SERVO_CH)]) {
        return false;
      }
    }
  }
  for (uint8_t joint = 0; joint < SETTINGS_JOINTS; joint++) {
    int16_t low = values[settings_joint_low_key(joint)];
    int16_t high = values[settings_joint_high_key(joint)];
    int16_t home = values[settings_home_key(joint)];
    if (low >= high || home < low || home > high) return false;
  }
  return true;
}

bool settings_apply(const settings_change *changes, uint8_t count) {
  // Checked as they will be kept: rounded to each key's unit, all together.
  int16_t candidate[SETTINGS_COUNT];
  memcpy(candidate, setting_values, sizeof(candidate));
  for (uint8_t i = 0; i < count; i++) {
    if ((unsigned)changes[i].key >= SETTINGS_COUNT) return false;
    if (!value_in_range(changes[i].key, changes[i].value)) return false;
    candidate[changes[i].key] = encode(changes[i].key, changes[i].value);
  }
  if (!consistent(candidate)) return false;
  memcpy(setting_values, candidate, sizeof(setting_values));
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
#define CRC_ADDRESS (SETTINGS_ADDRESS + HEADER_SIZE + sizeof(setting_values))
static const uint8_t block_header[HEADER_SIZE] = {'H', 'P', SETTINGS_VERSION, SETTINGS_COUNT};

// Both the AVR and the hosts the tests run on are little-endian: the values' bytes in
// RAM are the block's bytes.
static uint16_t crc_in_storage(const settings_storage *storage) {
  uint16_t crc = CRC_START;
  for (uint16_t address = SETTINGS_ADDRESS; address < CRC_ADDRESS; address++) {
    uint8_t byte = storage->read(address);
    crc = settings_crc16(&byte, 1, crc);
  }
  return crc;
}

static uint16_t stored_crc(const settings_storage *storage) {
  return (uint16_t)((uint16_t)storage->read(CRC_ADDRESS) << 8 | storage->read(CRC_ADDRESS + 1));
}

// Out of line: inlined into the sketch's setup(), and with it into main(), its buffer
// would stay on the stack for good.
__attribute__((noinline)) settings_origin settings_load(const settings_storage *storage) {
  settings_load_defaults();
  if (storage->read(SETTINGS_ADDRESS) != block_header[0] ||
      storage->read(SETTINGS_ADDRESS + 1) != block_header[1]) {
    return SETTINGS_BLANK;
  }
  // An older block has another length: its CRC sits elsewhere, so check the version first.
  if (storage->read(SETTINGS_ADDRESS + 2) != block_header[2] ||
      storage->read(SETTINGS_ADDRESS + 3) != block_header[3]) {
    return SETTINGS_OLD_VERSION;
  }
  if (crc_in_storage(storage) != stored_crc(storage)) return SETTINGS_BAD_CRC;

  int16_t loaded[SETTINGS_COUNT];
  uint8_t *bytes = (uint8_t *)loaded;
  for (uint16_t i = 0; i < sizeof(loaded); i++) bytes[i] = storage->read(SETTINGS_ADDRESS + HEADER_SIZE + i);
  for (uint8_t k = 0; k < SETTINGS_COUNT; k++) {
    if (!value_in_range((setting_key)k, decode((setting_key)k, loaded[k]))) return SETTINGS_OLD_VERSION;
  }
  if (!consistent(loaded)) return SETTINGS_OLD_VERSION;
  memcpy(setting_values, loaded, sizeof(setting_values));
  return SETTINGS_FROM_STORAGE;
}

bool settings_save(const settings_storage *storage) {
  const uint8_t *values = (const uint8_t *)setting_values;
  uint16_t crc = settings_crc16(block_header, HEADER_SIZE, CRC_START);
  crc = settings_crc16(values, sizeof(setting_values), crc);
  for (uint8_t i = 0; i < HEADER_SIZE; i++) storage->write(SETTINGS_ADDRESS + i, block_header[i]);
  for (uint16_t i = 0; i < sizeof(setting_values); i++) {
    storage->write(SETTINGS_ADDRESS + HEADER_SIZE + i, values[i]);
  }
  storage->write(CRC_ADDRESS, (uint8_t)(crc >> 8));
  storage->write(CRC_ADDRESS + 1, (uint8_t)crc);
  // Read back: a worn or write-protected EEPROM must not be reported as saved.
  return crc_in_storage(storage) == crc && stored_crc(storage) == crc;
}
