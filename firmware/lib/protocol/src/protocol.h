// HuePick serial protocol (docs/protocol.md): line framing, parsing one JSON line into a
// request, and the tables of statuses, keys and commands every reply is built from.
//
// Parsing checks only what the line itself says (syntax, key names, types, ranges);
// whether the arm can do it (reach, busy, settings names) is the controller's call.
#ifndef HUEPICK_PROTOCOL_H
#define HUEPICK_PROTOCOL_H

#include <stdint.h>

// Longest accepted line in bytes, its ending (LF, CR or CRLF) not included.
#ifndef PROTO_LINE_MAX
#define PROTO_LINE_MAX 96
#endif
// Tokens one line may hold (each string, number, literal, object, array; a pair is two).
#ifndef PROTO_MAX_TOKENS
#define PROTO_MAX_TOKENS 30
#endif
// Settings one `set` line may carry.
#ifndef PROTO_MAX_SETTINGS
#define PROTO_MAX_SETTINGS 10
#endif

#if PROTO_LINE_MAX > 250
#error "PROTO_LINE_MAX must fit the uint8_t offsets of proto_slice"
#endif

// Every reply is built from exactly one of these: X(ID, "word"), the word the wire's
// "error" value (and "ok").
#define PROTO_STATUSES(X)               \
  X(OK, "ok")                           \
  X(BAD_JSON, "bad_json")               \
  X(LINE_TOO_LONG, "line_too_long")     \
  X(UNKNOWN_COMMAND, "unknown_command") \
  X(UNKNOWN_KEY, "unknown_key")         \
  X(MISSING_VALUE, "missing_value")     \
  X(BAD_VALUE, "bad_value")             \
  X(UNREACHABLE, "unreachable")         \
  X(BUSY, "busy")                       \
  X(EEPROM, "eeprom")                   \
  X(PWM_FAULT, "pwm_fault")             \
  X(INPUT_OVERRUN, "input_overrun")

#define PROTO_STATUS_ENUM(id, word) PROTO_##id,
typedef enum : uint8_t { PROTO_STATUSES(PROTO_STATUS_ENUM) PROTO_STATUS_COUNT } proto_status;
#undef PROTO_STATUS_ENUM

// The snake_case word of a status (one of the above), as a flash string (see flashstr.h).
const char *proto_status_name(proto_status status);

// The JSON literals as one flash string: "true" at PROTO_TRUE, "false" at PROTO_FALSE,
// "null" at PROTO_NULL, each NUL-terminated.
extern const char proto_literals[];
#define PROTO_TRUE (proto_literals + 0)
#define PROTO_FALSE (proto_literals + 5)
#define PROTO_NULL (proto_literals + 11)

// Accepted ranges of request values (settings have their own, see settings.h), by kind:
// MM |v| <= 5000 mm, DEG |v| <= 180 deg, SPEED 1 .. 360 deg/s, US 500 .. 2500 µs,
// SETTING any finite number (a setting's own range is the settings' check), CHANNEL
// 0 .. 15, PLATE 1 .. 4, JOINT a joint word or 0 .. 5 (protocol.cpp's kind_ranges);
// ids 0 .. 2^31-1.
#define PROTO_ID_MAX 2147483647L
typedef enum : uint8_t {
  PROTO_KIND_MM = 0,  // the numbers kept as floats come first
  PROTO_KIND_DEG,
  PROTO_KIND_SPEED,
  PROTO_KIND_US,
  PROTO_KIND_SETTING,  // the value of a set line's setting
  PROTO_KIND_CHANNEL,  // whole numbers kept as uint8_t
  PROTO_KIND_PLATE,
  PROTO_KIND_JOINT,  // a servo name of the settings (settings_servo_names) or its index
  PROTO_KIND_BOOL,
  PROTO_KIND_WORD,   // a string, kept as a slice of the line
  PROTO_KIND_POINT,  // [x, y] in MM
  PROTO_KIND_CMD,    // read first by every command
  PROTO_KIND_ID
} proto_kind;

// The keys of a request line: X(ID, "word", kind, field of proto_request). A jog's
// steps share the fields of a move's target: no command takes both.
#define PROTO_KEYS(ROW)                    \
  ROW(X, "x", MM, x)                       \
  ROW(Y, "y", MM, y)                       \
  ROW(Z, "z", MM, z)                       \
  ROW(PITCH, "pitch", DEG, pitch)          \
  ROW(DX, "dx", MM, x)                     \
  ROW(DY, "dy", MM, y)                     \
  ROW(DZ, "dz", MM, z)                     \
  ROW(DPITCH, "dpitch", DEG, pitch)        \
  ROW(SPEED, "speed", SPEED, speed)        \
  ROW(LINE, "line", BOOL, line)            \
  ROW(PLATE, "plate", PLATE, plate)        \
  ROW(TO, "to", POINT, to)                 \
  ROW(OPEN, "open", BOOL, open)            \
  ROW(KEY, "key", WORD, key)               \
  ROW(JOINT, "joint", JOINT, joint)        \
  ROW(DEG, "deg", DEG, deg)                \
  ROW(CH, "ch", CHANNEL, ch)               \
  ROW(US, "us", US, us)                    \
  ROW(CMD, "cmd", CMD, command)            \
  ROW(ID, "id", ID, id)

#define PROTO_KEY_ENUM(id, word, kind, field) PROTO_KEY_##id,
typedef enum : uint8_t { PROTO_KEYS(PROTO_KEY_ENUM) PROTO_KEY_COUNT, PROTO_KEY_NONE = PROTO_KEY_COUNT } proto_key;
#undef PROTO_KEY_ENUM
// A set of keys, one bit each (the request's, a command's).
typedef uint32_t proto_keys;
#define PROTO_BIT(id) ((proto_keys)1 << PROTO_KEY_##id)

// The word of a key, as a flash string.
const char *proto_key_name(proto_key key);

// What a command needs before it runs, and whether its success reply is a plain ok.
#define PROTO_NEEDS_NO_PICK 0x01  // refused with busy during a pick
#define PROTO_NEEDS_PWM 0x02      // refused with pwm_fault while the board does not answer
#define PROTO_NEEDS_IDLE 0x04     // refused with busy while the arm moves or picks
#define PROTO_REPLIES_PLAIN 0x08  // the handler writes no reply of its own: {"ok":true}
#define PROTO_MOTION (PROTO_NEEDS_NO_PICK | PROTO_NEEDS_PWM)

// The commands: X(ID, "word", keys taken, keys required, needs, handler). Every command
// also takes "id"; a line without "cmd" is a move. The protocol reads the words and
// keys, the controller the needs and the handler (command_<handler>).
#define PROTO_COMMANDS(ROW)                                                                                      \
  ROW(MOVE, "move", PROTO_BIT(X) | PROTO_BIT(Y) | PROTO_BIT(Z) | PROTO_BIT(PITCH) | PROTO_BIT(SPEED) | PROTO_BIT(LINE), \
    PROTO_BIT(X) | PROTO_BIT(Y), PROTO_MOTION, move)                                                           \
  ROW(PICK, "pick", PROTO_BIT(X) | PROTO_BIT(Y) | PROTO_BIT(Z) | PROTO_BIT(PLATE) | PROTO_BIT(TO),              \
    PROTO_BIT(X) | PROTO_BIT(Y), PROTO_MOTION | PROTO_REPLIES_PLAIN, pick)                                     \
  ROW(GRIP, "grip", PROTO_BIT(OPEN), PROTO_BIT(OPEN), PROTO_MOTION | PROTO_REPLIES_PLAIN, grip)                  \
  ROW(HOME, "home", 0, 0, PROTO_MOTION, home)                                                                    \
  ROW(JOINT, "joint", PROTO_BIT(JOINT) | PROTO_BIT(DEG), PROTO_BIT(JOINT) | PROTO_BIT(DEG), PROTO_MOTION, joint) \
  ROW(PULSE, "pulse", PROTO_BIT(CH) | PROTO_BIT(US), PROTO_BIT(CH) | PROTO_BIT(US), PROTO_MOTION, pulse)         \
  ROW(JOG, "jog", PROTO_BIT(DX) | PROTO_BIT(DY) | PROTO_BIT(DZ) | PROTO_BIT(DPITCH) | PROTO_BIT(SPEED), 0,          \
    PROTO_MOTION | PROTO_NEEDS_IDLE, jog)                                                                        \
  ROW(STOP, "stop", 0, 0, 0, stop)                                                                               \
  ROW(STATUS, "status", 0, 0, 0, status)                                                                         \
  ROW(HELP, "help", 0, 0, 0, help)                                                                               \
  ROW(GET, "get", PROTO_BIT(KEY), 0, 0, get)                                                                     \
  ROW(SET, "set", 0, 0, PROTO_NEEDS_IDLE | PROTO_REPLIES_PLAIN, settings)                                        \
  ROW(SAVE, "save", 0, 0, PROTO_NEEDS_IDLE | PROTO_REPLIES_PLAIN, save)                                          \
  ROW(DEFAULTS, "defaults", 0, 0, PROTO_NEEDS_IDLE | PROTO_REPLIES_PLAIN, settings)

#define PROTO_COMMAND_ENUM(id, word, keys, required, needs, handler) PROTO_CMD_##id,
typedef enum : uint8_t { PROTO_COMMANDS(PROTO_COMMAND_ENUM) PROTO_COMMAND_COUNT } proto_command;
#undef PROTO_COMMAND_ENUM

// The word of a command (flash string) and the keys it takes (PROTO_BIT()s, id not among them).
const char *proto_command_name(proto_command command);
proto_keys proto_command_keys(proto_command command);

typedef struct {
  uint8_t start, length;  // bytes of the line
} proto_slice;

typedef struct {
  proto_slice name;
  float value;
} proto_setting;

typedef struct {
  proto_command command;
  uint8_t has_id;
  int32_t id;
  proto_keys has;  // PROTO_BIT()s of the keys the line gave
  // The key an error is about: a key of the line (error_key.length != 0), else a key
  // the line lacks (error_missing, PROTO_KEY_NONE when none).
  proto_slice error_key;
  proto_key error_missing;
  // A set line carries only settings, any other line none: the two share the space
  // (the request sits on the stack under the IK solve).
  union {
    struct {
      float x, y, z, pitch, speed;  // move, pick
      float deg, us;                // joint, pulse
      float to[2];                  // pick
      uint8_t plate, open, joint, ch, line;
      proto_slice key;  // get
    };
    struct {
      uint8_t setting_count;
      proto_setting settings[PROTO_MAX_SETTINGS];  // names not yet checked against the table
    };
  };
} proto_request;

static inline bool proto_has(const proto_request *request, proto_key key) {
  return (request->has >> key) & 1u;
}

// Parses one line (without its ending). A bare `help` or `?` is the help command. The line
// may be rewritten in place (angle-bracket framing). On error the request still carries the id when the line had a valid one,
// so the error reply can echo it.
proto_status proto_parse(char *line, uint8_t length, proto_request *request);

// Line framing: bytes in, whole lines out. A line ends at LF, CR or CRLF (one ending,
// also when the CR and the LF come in different reads); a line longer than
// PROTO_LINE_MAX is dropped up to its ending and reported once as PROTO_LINE_OVERFLOW.
typedef enum : uint8_t {
  PROTO_LINE_PENDING = 0,  // no complete line yet
  PROTO_LINE_READY,        // line/length hold a complete line
  PROTO_LINE_OVERFLOW,     // a too long line just ended
  PROTO_LINE_BINARY,       // a line holding a NUL byte just ended (never valid JSON)
  PROTO_LINE_OVERRUN       // a line that may have lost bytes in a receive overrun just ended
} proto_line_event;

typedef struct {
  char line[PROTO_LINE_MAX + 1];  // NUL-terminated when READY
  uint8_t length;
  // What the line's ending will return (READY, OVERFLOW, BINARY or OVERRUN); PENDING once
  // it has returned it: the next byte begins a new line.
  uint8_t event;
  // Receive overruns still ahead (see proto_framer_waiting()), while gap_ahead: the bytes
  // to come before the first and before the last possible gap. Every line from the one
  // the first gap falls in to the one the last falls in ends as OVERRUN: the bytes
  // between two gaps cannot be told apart from those of one longer gap.
  uint8_t gap_ahead;
  uint8_t before_first_gap, before_last_gap;
  uint8_t after_cr;  // the last byte was a CR: an LF now is the rest of its ending
} proto_framer;

void proto_framer_init(proto_framer *framer);
proto_line_event proto_framer_push(proto_framer *framer, uint8_t byte);
// Before reading from a receive ring that drops bytes arriving while it is full: `waiting`
// bytes wait in it, `capacity` is the most it holds. Only reading frees space, so a ring
// found full may have dropped bytes since it filled, right after those waiting (which
// are intact). The line the byte after them falls in then ends as PROTO_LINE_OVERRUN;
// below capacity nothing is marked.
void proto_framer_waiting(proto_framer *framer, uint8_t waiting, uint8_t capacity);

#endif
