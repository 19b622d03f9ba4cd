// HuePick settings: one table of keys (name, default, range), the values in RAM, and
// two CRC-checked slots in a byte storage (the EEPROM on the Uno).
//
// A save writes the slot it did not load from, so a power cut at any byte of it leaves
// the other slot and the settings before the save. Slot layout (SETTINGS_SLOT_BYTES):
//   0   'H' 'S' version count (a slot of this version with fewer values than the table
//       loads them, and the keys after them keep their defaults)
//   4   sequence, uint16 little-endian: the newer of two slots has the higher one, in
//       wrapping order (one save after the other differs by 1)
//   6   count little-endian int16 values, in the key's unit (0.1 for real values, 0.01
//       for rates, 1 for integers), in table order
//   ..  0xFF up to the last two bytes
//   -2  CRC-16/CCITT of every byte before it, high byte first
// The CRC sits at the slot's end whatever the layout, so it is checked before the version
// and the count are believed.
#ifndef HUEPICK_SETTINGS_H
#define HUEPICK_SETTINGS_H

#include <stdint.h>

#define SETTINGS_VERSION 2
#ifndef SETTINGS_ADDRESS
#define SETTINGS_ADDRESS 0  // first storage byte of slot 0; slot 1 follows it
#endif
#ifndef SETTINGS_SLOT_BYTES
#define SETTINGS_SLOT_BYTES 256
#endif
#define SETTINGS_SLOTS 2
#define SETTINGS_SLOT_HEADER 6  // magic, version, count, sequence
// The single-copy block of firmware 0.1 ('H' 'P' 1 count, values, CRC right after them, at
// SETTINGS_ADDRESS) is no slot: it reads as bad_crc, and the first save goes to slot 1.

// Value kinds, numbered by their decimals: an integer; a real kept to 0.1; a rate kept
// to 0.01 with |v| >= 1 (a rate's default is written in hundredths). |value / unit| must
// fit an int16.
#define SETTING_INTEGER 0
#define SETTING_REAL 1
#define SETTING_RATE 2

// Ranges shared by several keys: X(name, low, high).
#define SETTINGS_RANGES(X)   \
  X(LENGTH, 10, 500)         \
  X(HEIGHT, 0, 500)          \
  X(PLACE, -2000, 2000)      \
  X(ANGLE, -180, 180)        \
  X(SPEED, 1, 360)           \
  X(ACCEL, 1, 3000)          \
  X(ADDRESS, 64, 127)        \
  X(CHANNEL, 0, 15)          \
  X(ZERO, 0, 3000)           \
  X(US_DEG, -50, 50)         \
  X(PULSE, 300, 2700)         \
  X(SOLVER, 0, 1)

// Every servo's default pulse range (µs).
#define SETTINGS_DEFAULT_MIN_US 500
#define SETTINGS_DEFAULT_MAX_US 2500

// X(enum, "name", default, range, kind)  -- the order is the storage order; a key is
// added at the end, so that a slot saved before it still loads (the key takes its default).
#define SETTINGS_SERVO(X, ID, name, rate)                                  \
  X(ID##_CH, name "_ch", SETTINGS_SERVO_CHANNEL_##ID, CHANNEL, SETTING_INTEGER) \
  X(ID##_ZERO, name "_zero", 1500, ZERO, SETTING_INTEGER)                  \
  X(ID##_US_DEG, name "_us_deg", rate, US_DEG, SETTING_RATE)               \
  X(ID##_MIN, name "_min", SETTINGS_DEFAULT_MIN_US, PULSE, SETTING_INTEGER) \
  X(ID##_MAX, name "_max", SETTINGS_DEFAULT_MAX_US, PULSE, SETTING_INTEGER)
#define SETTINGS_JOINT(X, ID, name)                  \
  X(ID##_LO, name "_lo", -90, ANGLE, SETTING_REAL)    \
  X(ID##_HI, name "_hi", 90, ANGLE, SETTING_REAL)

// Plates 2 .. 4 (plate 1 is plate_x/y/z), each at the plate height 20 mm by default.
#define SETTINGS_PLATE(X, N, x, y)                                 \
  X(PLATE##N##_X, "plate" #N "_x", x, PLACE, SETTING_REAL)         \
  X(PLATE##N##_Y, "plate" #N "_y", y, PLACE, SETTING_REAL)         \
  X(PLATE##N##_Z, "plate" #N "_z", 20, HEIGHT, SETTING_REAL)

#define SETTINGS_SERVO_CHANNEL_BASE 0
#define SETTINGS_SERVO_CHANNEL_SHOULDER 1
#define SETTINGS_SERVO_CHANNEL_ELBOW 2
#define SETTINGS_SERVO_CHANNEL_WRIST 3
#define SETTINGS_SERVO_CHANNEL_ROLL 4
#define SETTINGS_SERVO_CHANNEL_GRIP 5

#define SETTINGS_TABLE(X)                                    \
  X(L1, "L1", 105, LENGTH, SETTING_REAL)                     \
  X(L2, "L2", 98, LENGTH, SETTING_REAL)                      \
  X(L3, "L3", 150, LENGTH, SETTING_REAL)                     \
  X(BASE_H, "base_h", 70, HEIGHT, SETTING_REAL)              \
  X(ARM_X, "arm_x", 0, PLACE, SETTING_REAL)                  \
  X(ARM_Y, "arm_y", 0, PLACE, SETTING_REAL)                  \
  X(ARM_YAW, "arm_yaw", 0, ANGLE, SETTING_REAL)              \
  X(PITCH, "pitch", 90, ANGLE, SETTING_REAL)                 \
  X(GRASP_Z, "grasp_z", 15, HEIGHT, SETTING_REAL)            \
  X(HOVER_Z, "hover_z", 60, HEIGHT, SETTING_REAL)            \
  X(PLATE_X, "plate_x", 60, PLACE, SETTING_REAL)             \
  X(PLATE_Y, "plate_y", -150, PLACE, SETTING_REAL)           \
  X(PLATE_Z, "plate_z", 20, HEIGHT, SETTING_REAL)            \
  SETTINGS_PLATE(X, 2, 60, 150)                              \
  SETTINGS_PLATE(X, 3, 150, -100)                            \
  SETTINGS_PLATE(X, 4, 150, 100)                             \
  X(SPEED, "speed", 90, SPEED, SETTING_REAL)                 \
  X(ACCEL, "accel", 180, ACCEL, SETTING_REAL)                \
  X(GRIP_OPEN, "grip_open", 60, ANGLE, SETTING_REAL)         \
  X(GRIP_CLOSED, "grip_closed", 0, ANGLE, SETTING_REAL)      \
  X(ROLL, "roll", 0, ANGLE, SETTING_REAL)                    \
  X(PCA_ADDR, "pca_addr", 64, ADDRESS, SETTING_INTEGER)      \
  X(HOME_BASE, "home_base", 0, ANGLE, SETTING_REAL)          \
  X(HOME_SHOULDER, "home_shoulder", 0, ANGLE, SETTING_REAL)  \
  X(HOME_ELBOW, "home_elbow", 60, ANGLE, SETTING_REAL)       \
  X(HOME_WRIST, "home_wrist", 60, ANGLE, SETTING_REAL)       \
  SETTINGS_SERVO(X, BASE, "base", 1111)                      \
  SETTINGS_SERVO(X, SHOULDER, "shoulder", -1111)             \
  SETTINGS_SERVO(X, ELBOW, "elbow", 1111)                    \
  SETTINGS_SERVO(X, WRIST, "wrist", -1111)                   \
  SETTINGS_SERVO(X, ROLL, "roll", 1111)                      \
  SETTINGS_SERVO(X, GRIP, "grip", 1111)                      \
  SETTINGS_JOINT(X, BASE, "base")                            \
  SETTINGS_JOINT(X, SHOULDER, "shoulder")                    \
  SETTINGS_JOINT(X, ELBOW, "elbow")                          \
  SETTINGS_JOINT(X, WRIST, "wrist")                          \
  X(IK, "ik", 0, SOLVER, SETTING_INTEGER)

#define SETTINGS_ENUM_ENTRY(id, name, value, range, kind) SETTING_##id,
typedef enum : uint8_t { SETTINGS_TABLE(SETTINGS_ENUM_ENTRY) SETTINGS_COUNT, SETTING_NONE = SETTINGS_COUNT } setting_key;
#undef SETTINGS_ENUM_ENTRY

// Servos in wire order (status "pulses"), and the per-servo fields of the table.
#define SETTINGS_SERVOS 6
// The servos' names in that order, as a word list in flash (see flashstr.h): the first
// part of their keys' names, and the joint words of the protocol.
extern const char settings_servo_names[];
#define SETTINGS_JOINTS 4  // base, shoulder, elbow, wrist: the ones with angle limits
typedef enum : uint8_t { SERVO_CH = 0, SERVO_ZERO, SERVO_US_DEG, SERVO_MIN, SERVO_MAX, SERVO_FIELDS } servo_field;
static inline setting_key settings_servo_key(uint8_t servo, servo_field which) {
  return (setting_key)(SETTING_BASE_CH + servo * SERVO_FIELDS + which);
}
static inline setting_key settings_joint_low_key(uint8_t joint) {
  return (setting_key)(SETTING_BASE_LO + 2 * joint);
}
static inline setting_key settings_joint_high_key(uint8_t joint) {
  return (setting_key)(SETTING_BASE_HI + 2 * joint);
}
// Plate n (1 .. SETTINGS_PLATES): plate_x/y/z are plate 1, the others follow it.
#define SETTINGS_PLATES 4
static inline setting_key settings_plate_key(uint8_t plate, uint8_t coordinate) {
  return (setting_key)(SETTING_PLATE_X + 3 * (plate - 1) + coordinate);
}
static inline setting_key settings_home_key(uint8_t joint) {
  return (setting_key)(SETTING_HOME_BASE + joint);
}

// Byte storage; the sketch backs it with the EEPROM, tests with an array.
typedef struct {
  uint8_t (*read)(uint16_t address);
  void (*write)(uint16_t address, uint8_t value);  // may skip bytes that already match
} settings_storage;

// Why the boot has the settings it has, in rising order of what was found: with no
// usable slot, the boot reports the furthest any slot got.
typedef enum : uint8_t {
  SETTINGS_FROM_STORAGE = 0,
  SETTINGS_BLANK,        // every slot erased
  SETTINGS_BAD_CRC,      // no slot whose CRC matches
  SETTINGS_OLD_VERSION,  // a valid slot of another layout
  SETTINGS_BAD_VALUES    // a valid slot whose values fail the range and consistency checks
} settings_origin;

static_assert(SETTINGS_SLOT_HEADER + 2 * SETTINGS_COUNT + 2 <= SETTINGS_SLOT_BYTES, "the table fits a slot");

void settings_load_defaults(void);
// Loads the newest usable slot, or the defaults when there is none (the result says why).
settings_origin settings_load(const settings_storage *storage);
// The slot the settings came from at load or went to at the last save; SETTINGS_SLOTS for none.
uint8_t settings_slot(void);
// Writes the slot it did not load from and reads every byte back; false when the read-back
// differs (then the slot it loaded from still holds the settings before).
bool settings_save(const settings_storage *storage);

float settings_get(setting_key key);  // of a key of the table (not SETTING_NONE)
// The values of `count` consecutive keys from `first` (the home pose: 4 from SETTING_HOME_BASE).
void settings_get_run(setting_key first, uint8_t count, float *values);
// Where the stored int16 of a key is (whole units for integer keys: channels, pulses, the
// address); the keys of one servo follow each other.
const int16_t *settings_raw(setting_key key);
// SETTING_NONE when the name is not in the table.
setting_key settings_find(const char *name, uint8_t length);
// Longest name plus its NUL ("shoulder_us_deg").
#define SETTINGS_NAME_MAX 16
// Writes the key's name, NUL-terminated, into `name`; returns its length. The names are
// put together from parts (servo or joint + field), as the table above spells them.
uint8_t settings_name(setting_key key, char name[SETTINGS_NAME_MAX]);
uint8_t settings_decimals(setting_key key);  // the key's unit: 0 integers, 1 reals, 2 rates

typedef struct {
  setting_key key;
  float value;
} settings_change;

// Checks every change (range, kind) and the consistency of the result (min < max,
// lo < hi, the home pose inside the limits, distinct channels); applies all or none.
bool settings_apply(const settings_change *changes, uint8_t count);
// Whether one value alone is of its key's kind and in its range (settings_apply's first check).
bool settings_valid(setting_key key, float value);

uint16_t settings_crc16(const uint8_t *bytes, uint16_t length, uint16_t crc);

#endif
