// HuePick settings: one table of keys (name, default, range), the values in RAM, and
// a versioned, CRC-checked block in a byte storage (the EEPROM on the Uno).
//
// Storage block: 'H' 'P' version count, count little-endian floats, CRC-16/CCITT of
// all bytes before it (high byte first).
#ifndef HUEPICK_SETTINGS_H
#define HUEPICK_SETTINGS_H

#include <stdint.h>

#define SETTINGS_VERSION 1
#define SETTINGS_ADDRESS 0  // first storage byte of the block

// Value kinds: any number in range; an integer in range; a rate: in range and |v| >= 1.
#define SETTING_REAL 0
#define SETTING_INTEGER 1
#define SETTING_RATE 2

// X(enum, "name", default, low, high, kind)  -- the order is the storage order.
#define SETTINGS_SERVO(X, ID, name, sign)                                          \
  X(ID##_CH, name "_ch", SETTINGS_SERVO_CHANNEL_##ID, 0, 15, SETTING_INTEGER)      \
  X(ID##_ZERO, name "_zero", 1500, 0, 3000, SETTING_INTEGER)                      \
  X(ID##_US_DEG, name "_us_deg", sign 11.11f, -50, 50, SETTING_RATE)              \
  X(ID##_MIN, name "_min", 500, 300, 2700, SETTING_INTEGER)                       \
  X(ID##_MAX, name "_max", 2500, 300, 2700, SETTING_INTEGER)
#define SETTINGS_JOINT(X, ID, name)                              \
  X(ID##_LO, name "_lo", -90, -180, 180, SETTING_REAL)            \
  X(ID##_HI, name "_hi", 90, -180, 180, SETTING_REAL)

#define SETTINGS_SERVO_CHANNEL_BASE 0
#define SETTINGS_SERVO_CHANNEL_SHOULDER 1
#define SETTINGS_SERVO_CHANNEL_ELBOW 2
#define SETTINGS_SERVO_CHANNEL_WRIST 3
#define SETTINGS_SERVO_CHANNEL_ROLL 4
#define SETTINGS_SERVO_CHANNEL_GRIP 5

#define SETTINGS_TABLE(X)                                       \
  X(L1, "L1", 105, 10, 500, SETTING_REAL)                       \
  X(L2, "L2", 98, 10, 500, SETTING_REAL)                        \
  X(L3, "L3", 150, 10, 500, SETTING_REAL)                       \
  X(BASE_H, "base_h", 70, 0, 500, SETTING_REAL)                 \
  X(ARM_X, "arm_x", 0, -2000, 2000, SETTING_REAL)               \
  X(ARM_Y, "arm_y", 0, -2000, 2000, SETTING_REAL)               \
  X(ARM_YAW, "arm_yaw", 0, -180, 180, SETTING_REAL)             \
  X(PITCH, "pitch", 90, -180, 180, SETTING_REAL)                \
  X(GRASP_Z, "grasp_z", 15, 0, 500, SETTING_REAL)               \
  X(HOVER_Z, "hover_z", 60, 0, 500, SETTING_REAL)               \
  X(PLATE_X, "plate_x", 60, -2000, 2000, SETTING_REAL)          \
  X(PLATE_Y, "plate_y", -150, -2000, 2000, SETTING_REAL)        \
  X(PLATE_Z, "plate_z", 20, 0, 500, SETTING_REAL)               \
  X(SPEED, "speed", 90, 1, 360, SETTING_REAL)                   \
  X(ACCEL, "accel", 180, 1, 3600, SETTING_REAL)                 \
  X(GRIP_OPEN, "grip_open", 60, -180, 180, SETTING_REAL)        \
  X(GRIP_CLOSED, "grip_closed", 0, -180, 180, SETTING_REAL)     \
  X(ROLL, "roll", 0, -180, 180, SETTING_REAL)                   \
  X(PCA_ADDR, "pca_addr", 64, 64, 127, SETTING_INTEGER)         \
  X(HOME_BASE, "home_base", 0, -180, 180, SETTING_REAL)         \
  X(HOME_SHOULDER, "home_shoulder", 0, -180, 180, SETTING_REAL) \
  X(HOME_ELBOW, "home_elbow", 60, -180, 180, SETTING_REAL)      \
  X(HOME_WRIST, "home_wrist", 60, -180, 180, SETTING_REAL)      \
  SETTINGS_SERVO(X, BASE, "base", +)                            \
  SETTINGS_SERVO(X, SHOULDER, "shoulder", -)                    \
  SETTINGS_SERVO(X, ELBOW, "elbow", +)                          \
  SETTINGS_SERVO(X, WRIST, "wrist", -)                          \
  SETTINGS_SERVO(X, ROLL, "roll", +)                            \
  SETTINGS_SERVO(X, GRIP, "grip", +)                            \
  SETTINGS_JOINT(X, BASE, "base")                               \
  SETTINGS_JOINT(X, SHOULDER, "shoulder")                       \
  SETTINGS_JOINT(X, ELBOW, "elbow")                             \
  SETTINGS_JOINT(X, WRIST, "wrist")

#define SETTINGS_ENUM_ENTRY(id, name, value, low, high, kind) SETTING_##id,
typedef enum { SETTINGS_TABLE(SETTINGS_ENUM_ENTRY) SETTINGS_COUNT, SETTING_NONE = SETTINGS_COUNT } setting_key;
#undef SETTINGS_ENUM_ENTRY

// Servos in wire order (status "pulses"), and the per-servo fields of the table.
#define SETTINGS_SERVOS 6
#define SETTINGS_JOINTS 4  // base, shoulder, elbow, wrist: the ones with angle limits
typedef enum { SERVO_CH = 0, SERVO_ZERO, SERVO_US_DEG, SERVO_MIN, SERVO_MAX, SERVO_FIELDS } servo_field;
static inline setting_key settings_servo_key(uint8_t servo, servo_field which) {
  return (setting_key)(SETTING_BASE_CH + servo * SERVO_FIELDS + which);
}
static inline setting_key settings_joint_low_key(uint8_t joint) {
  return (setting_key)(SETTING_BASE_LO + 2 * joint);
}
static inline setting_key settings_joint_high_key(uint8_t joint) {
  return (setting_key)(SETTING_BASE_HI + 2 * joint);
}
static inline setting_key settings_home_key(uint8_t joint) {
  return (setting_key)(SETTING_HOME_BASE + joint);
}

// Byte storage; the sketch backs it with the EEPROM, tests with an array.
typedef struct {
  uint8_t (*read)(uint16_t address);
  void (*write)(uint16_t address, uint8_t value);  // may skip bytes that already match
} settings_storage;

typedef enum {
  SETTINGS_FROM_STORAGE = 0,
  SETTINGS_BLANK,        // no block (erased storage)
  SETTINGS_BAD_CRC,      // a block whose CRC does not match
  SETTINGS_OLD_VERSION   // a valid block of another version or with values out of range
} settings_origin;

#define SETTINGS_BLOCK_SIZE (4 + 4 * SETTINGS_COUNT + 2)

void settings_load_defaults(void);
// Loads the block, or the defaults when it is missing or invalid (the result says why).
settings_origin settings_load(const settings_storage *storage);
// Writes the block and reads it back; false when the read-back differs.
bool settings_save(const settings_storage *storage);

float settings_get(setting_key key);
// SETTING_NONE when the name is not in the table.
setting_key settings_find(const char *name, uint8_t length);
const char *settings_name(setting_key key);  // flash string
uint8_t settings_decimals(setting_key key);  // for reporting: 0 for integers, else 2

typedef struct {
  setting_key key;
  float value;
} settings_change;

// Checks every change (range, kind) and the consistency of the result (min < max,
// lo < hi, the home pose inside the limits, distinct channels); applies all or none.
bool settings_apply(const settings_change *changes, uint8_t count);

uint16_t settings_crc16(const uint8_t *bytes, uint16_t length, uint16_t crc);

#endif
