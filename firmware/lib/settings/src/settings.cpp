#include "settings.h"

#include <math.h>
#include <string.h>

#include "flashstr.h"

// The names, put together from parts: the keys before the home pose, and the last one,
// are whole words; home_<joint>; <servo>_<field> for the servo keys; <joint>_lo / _hi for
// the limits.
static const char plain_names[] FLASH_ATTR =
    "L1\0L2\0L3\0base_h\0arm_x\0arm_y\0arm_yaw\0pitch\0grasp_z\0hover_z\0plate_x\0plate_y\0plate_z\0"
    "plate2_x\0plate2_y\0plate2_z\0plate3_x\0plate3_y\0plate3_z\0plate4_x\0plate4_y\0plate4_z\0"
    "speed\0accel\0grip_open\0grip_closed\0roll\0pca_addr\0ik";
const char settings_servo_names[] FLASH_ATTR = "base\0shoulder\0elbow\0wrist\0roll\0grip\0";
static const char field_names[] FLASH_ATTR = "_ch\0_zero\0_us_deg\0_min\0_max\0_lo\0_hi";
static_assert(SETTING_HOME_BASE == SETTING_PCA_ADDR + 1 && SETTING_BASE_CH == SETTING_HOME_WRIST + 1 &&
                  SETTING_BASE_LO == SETTING_GRIP_MAX + 1 && SETTING_IK == SETTING_WRIST_HI + 1 && SETTINGS_COUNT == SETTING_IK + 1,
              "the name parts follow the table's groups");

#define SETTINGS_RANGE_ENUM(name, low, high) RANGE_##name,
typedef enum : uint8_t { SETTINGS_RANGES(SETTINGS_RANGE_ENUM) RANGE_COUNT } setting_range;
#undef SETTINGS_RANGE_ENUM
#define SETTINGS_RANGE_ENTRY(name, low, high) {low, high},
static const int16_t range_bounds[RANGE_COUNT][2] FLASH_ATTR = {SETTINGS_RANGES(SETTINGS_RANGE_ENTRY)};
#undef SETTINGS_RANGE_ENTRY

// Per key: its default in the key's unit (as kept) and kind << 4 | range.
#define SETTINGS_DEFAULT_ENTRY(id, name, value, range, kind) (int16_t)((kind) == SETTING_REAL ? (value) * 10 : (value)),
static const int16_t setting_defaults[SETTINGS_COUNT] FLASH_ATTR = {SETTINGS_TABLE(SETTINGS_DEFAULT_ENTRY)};
#undef SETTINGS_DEFAULT_ENTRY
#define SETTINGS_KIND_ENTRY(id, name, value, range, kind) (uint8_t)((kind) << 4 | RANGE_##range),
static const uint8_t setting_kinds[SETTINGS_COUNT] FLASH_ATTR = {SETTINGS_TABLE(SETTINGS_KIND_ENTRY)};
#undef SETTINGS_KIND_ENTRY

// Values in RAM as int16 in their unit: tenths for real values (0.1 mm, 0.1 deg),
// hundredths for rates (0.01 µs/deg), whole units for integers. As stored.
static int16_t setting_values[SETTINGS_COUNT];

OUT_OF_LINE static uint8_t kind_range(uint8_t key) { return flash_byte(&setting_kinds[key]); }

OUT_OF_LINE uint8_t settings_decimals(setting_key key) { return kind_range(key) >> 4; }

static const float units[3] FLASH_ATTR = {1.0f, 0.1f, 0.01f};

// Out of line: LTO copies it into every caller otherwise.
OUT_OF_LINE static float decode(uint8_t key, int16_t raw) {
  return raw * flash_float(&units[settings_decimals((setting_key)key)]);
}

void settings_load_defaults(void) { flash_copy(setting_values, setting_defaults, sizeof(setting_values)); }

OUT_OF_LINE float settings_get(setting_key key) {
  return decode(key, setting_values[key]);
}

void settings_get_run(setting_key first, uint8_t count, float *values) {
  for (uint8_t k = first; k < first + count; k++) *values++ = settings_get((setting_key)k);
}

const int16_t *settings_raw(setting_key key) { return &setting_values[key]; }

static uint8_t append(char *name, uint8_t length, const char *word) {
  while ((name[length] = flash_char(word++)) != '\0') length++;
  return length;
}

uint8_t settings_name(setting_key key, char name[SETTINGS_NAME_MAX]) {
  uint8_t k = key;
  if (k < SETTING_HOME_BASE) return append(name, 0, flash_word(plain_names, k));
  if (k == SETTING_IK) return append(name, 0, flash_word(plain_names, SETTING_HOME_BASE));
  if (k < SETTING_BASE_CH) return append(name, append(name, 0, FLASH_STR("home_")), flash_word(settings_servo_names, k - SETTING_HOME_BASE));
  uint8_t servo = 0, field;
  if (k < SETTING_BASE_LO) {
    // By subtraction: a division would link a library routine for this one use.
    for (field = (uint8_t)(k - SETTING_BASE_CH); field >= SERVO_FIELDS; field -= SERVO_FIELDS) servo++;
  } else {
    servo = (uint8_t)((k - SETTING_BASE_LO) >> 1);
    field = (uint8_t)(SERVO_FIELDS + ((k - SETTING_BASE_LO) & 1));
  }
  return append(name, append(name, 0, flash_word(settings_servo_names, servo)), flash_word(field_names, field));
}

setting_key settings_find(const char *text, uint8_t length) {
  for (uint8_t k = 0; k < SETTINGS_COUNT; k++) {
    char name[SETTINGS_NAME_MAX];
    if (settings_name((setting_key)k, name) == length && memcmp(name, text, length) == 0) return (setting_key)k;
  }
  return SETTING_NONE;
}

// The value in the key's unit, when it is in range and of the key's kind.
OUT_OF_LINE static bool encode(uint8_t key, float value, int16_t *raw) {
  uint8_t kind = kind_range(key);
  int16_t bounds[2];
  flash_copy(bounds, range_bounds[kind & 0x0F], sizeof(bounds));
  kind >>= 4;
  if (!(value >= bounds[0] && value <= bounds[1])) return false;  // NaN fails too
  float units_of = value / flash_float(&units[kind]);
  int16_t rounded = (int16_t)(units_of < 0.0f ? units_of - 0.5f : units_of + 0.5f);
  // In range, so the int16 holds it: whole when the rounding kept it.
  if (kind == SETTING_INTEGER && rounded != value) return false;
  if (kind == SETTING_RATE && fabsf(value) < 1.0f) return false;
  *raw = rounded;
  return true;
}

// Raw values compare like the values: a servo's min and max share their unit, and so
// do a joint's limits and its home angle.
static bool consistent(const int16_t *values) {
  for (uint8_t servo = 0; servo < SETTINGS_SERVOS; servo++) {
    const int16_t *fields = values + settings_servo_key(servo, SERVO_CH);
    if (fields[SERVO_MIN] >= fields[SERVO_MAX]) return false;
    for (uint8_t other = 0; other < servo; other++) {
      if (values[settings_servo_key(other, SERVO_CH)] == fields[SERVO_CH]) return false;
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

bool settings_valid(setting_key key, float value) {
  int16_t raw;
  return key < SETTINGS_COUNT && encode(key, value, &raw);
}

bool settings_apply(const settings_change *changes, uint8_t count) {
  // Checked as they will be kept: rounded to each key's unit, all together.
  int16_t candidate[SETTINGS_COUNT];
  memcpy(candidate, setting_values, sizeof(candidate));
  for (uint8_t i = 0; i < count; i++) {
    uint8_t key = changes[i].key;
    if (key >= SETTINGS_COUNT || !encode(key, changes[i].value, &candidate[key])) return false;
  }
  if (!consistent(candidate)) return false;
  memcpy(setting_values, candidate, sizeof(setting_values));
  return true;
}

OUT_OF_LINE static uint16_t crc_step(uint16_t crc, uint8_t byte) {
  crc ^= (uint16_t)((uint16_t)byte << 8);
  for (uint8_t bit = 0; bit < 8; bit++) crc = (crc & 0x8000u) ? (uint16_t)((crc << 1) ^ 0x1021u) : (uint16_t)(crc << 1);
  return crc;
}

uint16_t settings_crc16(const uint8_t *bytes, uint16_t length, uint16_t crc) {
  while (length--) crc = crc_step(crc, *bytes++);
  return crc;
}

// Where the last load or save found the settings, the slot the next save writes, and the
// sequence of the newest slot of this layout (the next save's is one more).
static uint8_t settings_current_slot = SETTINGS_SLOTS;
static uint8_t settings_next_slot;
static uint16_t settings_sequence;
static const settings_storage *settings_io;

static const uint8_t settings_header[4] FLASH_ATTR = {'H', 'S', SETTINGS_VERSION, SETTINGS_COUNT};
#define SETTINGS_HEADER_COUNT 3  // the header byte that holds the count

static uint16_t slot_address(uint8_t slot) { return (uint16_t)(SETTINGS_ADDRESS + slot * SETTINGS_SLOT_BYTES); }

static uint8_t storage_byte(uint16_t address) { return settings_io->read(address); }

// A little-endian uint16 of the storage (a value, the sequence).
static uint16_t storage_word(uint16_t address) {
  return (uint16_t)(storage_byte(address) | storage_byte((uint16_t)(address + 1)) << 8);
}

// What a slot holds, short of its values: FROM_STORAGE for a valid slot of this layout.
// A CRC-16/CCITT over bytes that end in their own CRC (high byte first) is 0.
static settings_origin slot_layout(uint8_t slot) {
  const uint16_t base = slot_address(slot);
  uint16_t crc = 0xFFFFu;
  uint8_t all = 0xFFu;
  for (uint16_t i = 0; i < SETTINGS_SLOT_BYTES; i++) {
    uint8_t byte = storage_byte((uint16_t)(base + i));
    all &= byte;
    crc = crc_step(crc, byte);
  }
  if (crc != 0) return all == 0xFFu ? SETTINGS_BLANK : SETTINGS_BAD_CRC;
  for (uint8_t i = 0; i < SETTINGS_HEADER_COUNT; i++)
    if (storage_byte((uint16_t)(base + i)) != flash_byte(&settings_header[i])) return SETTINGS_OLD_VERSION;
  const uint8_t count = storage_byte((uint16_t)(base + SETTINGS_HEADER_COUNT));
  return count == 0 || count > SETTINGS_COUNT ? SETTINGS_OLD_VERSION : SETTINGS_FROM_STORAGE;
}

// Reads a slot's values into RAM (little-endian, as the AVR and the test hosts keep
// them) and checks them as a set would; the defaults stay when they fail. The keys after
// a shorter slot's count keep their defaults.
static bool take_values(uint8_t slot) {
  uint16_t address = (uint16_t)(slot_address(slot) + SETTINGS_SLOT_HEADER);
  const uint8_t count = storage_byte((uint16_t)(slot_address(slot) + SETTINGS_HEADER_COUNT));
  bool valid = true;
  for (uint8_t k = 0; k < count; k++, address += 2) {
    int16_t raw = (int16_t)storage_word(address);
    setting_values[k] = raw;
    valid &= encode(k, decode(k, raw), &raw);
  }
  if (valid && consistent(setting_values)) return true;
  settings_load_defaults();
  return false;
}

static uint16_t slot_sequence(uint8_t slot) {
  return storage_word((uint16_t)(slot_address(slot) + 4));
}

// FROM_STORAGE with the slot's values taken, BAD_VALUES when they fail, else its layout's verdict.
static settings_origin take_slot(uint8_t slot, settings_origin layout) {
  if (layout != SETTINGS_FROM_STORAGE) return layout;
  if (!take_values(slot)) return SETTINGS_BAD_VALUES;
  settings_current_slot = slot;
  settings_next_slot = (uint8_t)(slot ^ 1);
  return SETTINGS_FROM_STORAGE;
}

// Out of line: inlined into the sketch's setup(), and with it into main(), its locals
// would stay on the stack for good.
OUT_OF_LINE settings_origin settings_load(const settings_storage *storage) {
  settings_io = storage;
  settings_load_defaults();
  settings_current_slot = SETTINGS_SLOTS;
  const settings_origin layout0 = slot_layout(0), layout1 = slot_layout(1);
  const uint16_t sequence0 = slot_sequence(0), sequence1 = slot_sequence(1);
  const uint8_t newer = layout1 == SETTINGS_FROM_STORAGE &&
                        (layout0 != SETTINGS_FROM_STORAGE || (int16_t)(sequence1 - sequence0) > 0);
  settings_sequence = newer ? sequence1 : layout0 == SETTINGS_FROM_STORAGE ? sequence0 : 0;
  // The newer slot first; the older one when the newer's values fail.
  const settings_origin first = take_slot(newer, newer ? layout1 : layout0);
  if (first == SETTINGS_FROM_STORAGE) return first;
  const settings_origin second = take_slot((uint8_t)(newer ^ 1), newer ? layout0 : layout1);
  if (second == SETTINGS_FROM_STORAGE) return second;
  // No settings in use: the next save goes over the slot that holds less (erased or
  // unreadable before another layout's, which another firmware may still want).
  settings_next_slot = (uint8_t)(newer ^ (second < first));
  return first > second ? first : second;
}

uint8_t settings_slot(void) { return settings_current_slot; }

// Each byte read back: a worn or write-protected EEPROM must not be reported as saved.
static bool put_byte(uint16_t address, uint8_t value) {
  settings_io->write(address, value);
  return storage_byte(address) == value;
}

// The CRC is the slot's last bytes written: until they are, the slot is invalid and the
// other one is the newest valid.
bool settings_save(const settings_storage *storage) {
  settings_io = storage;
  const uint8_t slot = settings_next_slot;
  const uint16_t base = slot_address(slot);
  const uint16_t sequence = (uint16_t)(settings_sequence + 1u);
  uint8_t header[SETTINGS_SLOT_HEADER];
  flash_copy(header, settings_header, sizeof(settings_header));
  header[4] = (uint8_t)sequence;
  header[5] = (uint8_t)(sequence >> 8);
  const uint8_t *values = (const uint8_t *)setting_values;
  uint16_t crc = 0xFFFFu;
  for (uint16_t i = 0; i < SETTINGS_SLOT_BYTES; i++) {
    uint8_t byte = 0xFFu;
    if (i < SETTINGS_SLOT_HEADER) byte = header[i];
    else if (i < SETTINGS_SLOT_HEADER + sizeof(setting_values)) byte = values[i - SETTINGS_SLOT_HEADER];
    else if (i == SETTINGS_SLOT_BYTES - 2) byte = (uint8_t)(crc >> 8);
    else if (i == SETTINGS_SLOT_BYTES - 1) byte = (uint8_t)crc;
    if (i < SETTINGS_SLOT_BYTES - 2) crc = crc_step(crc, byte);
    if (!put_byte((uint16_t)(base + i), byte)) return false;
  }
  settings_current_slot = slot;
  settings_next_slot = (uint8_t)(slot ^ 1);
  settings_sequence = sequence;
  return true;
}
