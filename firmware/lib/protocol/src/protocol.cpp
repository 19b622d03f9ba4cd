#include "protocol.h"

#include <math.h>
#include <stddef.h>
#include <string.h>

#include "flashstr.h"

static const char status_ok[] FLASH_ATTR = "ok";
static const char status_bad_json[] FLASH_ATTR = "bad_json";
static const char status_line_too_long[] FLASH_ATTR = "line_too_long";
static const char status_unknown_command[] FLASH_ATTR = "unknown_command";
static const char status_unknown_key[] FLASH_ATTR = "unknown_key";
static const char status_missing_value[] FLASH_ATTR = "missing_value";
static const char status_bad_value[] FLASH_ATTR = "bad_value";
static const char status_unreachable[] FLASH_ATTR = "unreachable";
static const char status_busy[] FLASH_ATTR = "busy";
static const char status_eeprom[] FLASH_ATTR = "eeprom";
static const char status_pwm_fault[] FLASH_ATTR = "pwm_fault";

// Indexed by proto_status.
static const char *const status_names[PROTO_STATUS_COUNT] FLASH_ATTR = {
    status_ok,          status_bad_json,      status_line_too_long, status_unknown_command,
    status_unknown_key, status_missing_value, status_bad_value,     status_unreachable,
    status_busy,        status_eeprom,        status_pwm_fault,
};

const char *proto_status_name(proto_status status) {
  if ((unsigned)status >= PROTO_STATUS_COUNT) return status_bad_value;
  return flash_pointer(&status_names[status]);
}

// ---- line framing ----

void proto_framer_init(proto_framer *framer) { memset(framer, 0, sizeof(*framer)); }

proto_line_event proto_framer_push(proto_framer *framer, uint8_t byte) {
  if (framer->complete) {
    framer->length = 0;
    framer->overflow = 0;
    framer->binary = 0;
    framer->complete = 0;
  }
  if (byte == '\r') return PROTO_LINE_PENDING;
  if (byte == '\n') {
    framer->complete = 1;
    framer->line[framer->length] = '\0';
    if (framer->overflow) return PROTO_LINE_OVERFLOW;
    if (framer->binary) return PROTO_LINE_BINARY;
    return PROTO_LINE_READY;
  }
  if (framer->overflow) return PROTO_LINE_PENDING;
  if (framer->length >= PROTO_LINE_MAX) {
    framer->overflow = 1;
    return PROTO_LINE_PENDING;
  }
  if (byte == 0) framer->binary = 1;
  framer->line[framer->length++] = (char)byte;
  return PROTO_LINE_PENDING;
}

// ---- values ----

static bool is_digit(char c) { return c >= '0' && c <= '9'; }

// Strict JSON number grammar: -?(0|[1-9][0-9]*)(\.[0-9]+)?([eE][+-]?[0-9]+)?
// The digits are gathered in an integer (exact to 9 significant digits, 10 for the
// integers up to PROTO_ID_MAX; later ones only scale) and converted once. Overflow yields
// infinity, which every range check refuses. `integer` gets the value when it is a plain
// non-negative integer that fits an int32 (ids), else -1.
static bool parse_number(const char *text, uint8_t length, float *value, int32_t *integer) {
  const char *end = text + length;
  bool negative = text < end && *text == '-';
  if (negative) text++;
  if (text >= end || !is_digit(*text)) return false;
  if (*text == '0' && text + 1 < end && is_digit(text[1])) return false;
  uint32_t digits = 0;
  int16_t exponent = 0;
  bool fraction = false;
  for (; text < end; text++) {
    char c = *text;
    if (c == '.' && !fraction) {
      if (text + 1 >= end || !is_digit(text[1])) return false;
      fraction = true;
    } else if (!is_digit(c)) {
      break;
    } else if (digits < 100000000u || (!fraction && digits <= 214748364u)) {
      digits = digits * 10u + (uint32_t)(c - '0');
      if (fraction) exponent--;
    } else if (!fraction) {
      exponent++;
    }
  }
  bool scientific = text < end;  // only an exponent may follow
  if (scientific) {
    if ((*text | 0x20) != 'e') return false;
    text++;
    bool exponent_negative = text < end && *text == '-';
    if (text < end && (*text == '+' || *text == '-')) text++;
    if (text >= end) return false;
    int16_t written = 0;
    for (; text < end; text++) {
      if (!is_digit(*text)) return false;
      if (written < 1000) written = (int16_t)(written * 10 + (*text - '0'));
    }
    exponent = (int16_t)(exponent + (exponent_negative ? -written : written));
  }
  // exponent is 0 here only when no digit was dropped
  bool plain = !negative && !fraction && !scientific && exponent == 0;
  *integer = plain && digits <= (uint32_t)PROTO_ID_MAX ? (int32_t)digits : -1;
  float mantissa = (float)digits;
  // Scaling one decade at a time is exact enough for the few digits a request carries.
  for (; exponent > 0 && mantissa < 1e38f; exponent--) mantissa *= 10.0f;
  if (exponent > 0) mantissa = INFINITY;
  for (; exponent < 0 && mantissa != 0.0f; exponent++) mantissa /= 10.0f;
  *value = negative ? -mantissa : mantissa;
  return true;
}

static bool primitive_is_literal(const char *text, uint8_t length) {
  return flash_equals(text, length, FLASH_STR("true")) ||
         flash_equals(text, length, FLASH_STR("false")) ||
         flash_equals(text, length, FLASH_STR("null"));
}

// ---- keys ----

typedef enum : uint8_t {
  FIELD_CMD = 0,
  FIELD_X,
  FIELD_Y,
  FIELD_Z,
  FIELD_PITCH,
  FIELD_SPEED,
  FIELD_ID,
  FIELD_OPEN,
  FIELD_KEY,
  FIELD_COUNT,
  FIELD_NONE = FIELD_COUNT
} field;

#define BIT(field) (1u << (field))

static const char field_cmd[] FLASH_ATTR = "cmd";
static const char field_x[] FLASH_ATTR = "x";
static const char field_y[] FLASH_ATTR = "y";
static const char field_z[] FLASH_ATTR = "z";
static const char field_pitch[] FLASH_ATTR = "pitch";
static const char field_speed[] FLASH_ATTR = "speed";
static const char field_id[] FLASH_ATTR = "id";
static const char field_open[] FLASH_ATTR = "open";
static const char field_key[] FLASH_ATTR = "key";
static const char *const field_names[FIELD_COUNT] FLASH_ATTR = {
    field_cmd, field_x, field_y, field_z, field_pitch, field_speed, field_id, field_open, field_key,
};

typedef struct {
  const char *name;  // flash; NULL for the move, which has no cmd word
  uint16_t fields;   // keys the command takes
  uint16_t required;
} command_spec;

static const char command_pick[] FLASH_ATTR = "pick";
static const char command_grip[] FLASH_ATTR = "grip";
static const char command_home[] FLASH_ATTR = "home";
static const char command_stop[] FLASH_ATTR = "stop";
static const char command_status[] FLASH_ATTR = "status";
static const char command_get[] FLASH_ATTR = "get";
static const char command_set[] FLASH_ATTR = "set";
static const char command_save[] FLASH_ATTR = "save";
static const char command_defaults[] FLASH_ATTR = "defaults";

#define PLAIN (BIT(FIELD_CMD) | BIT(FIELD_ID))
// Indexed by proto_command.
static const command_spec command_specs[] FLASH_ATTR = {
    {NULL,
     BIT(FIELD_X) | BIT(FIELD_Y) | BIT(FIELD_Z) | BIT(FIELD_PITCH) | BIT(FIELD_SPEED) | BIT(FIELD_ID),
     BIT(FIELD_X) | BIT(FIELD_Y)},
    {command_pick, PLAIN | BIT(FIELD_X) | BIT(FIELD_Y) | BIT(FIELD_Z), BIT(FIELD_X) | BIT(FIELD_Y)},
    {command_grip, PLAIN | BIT(FIELD_OPEN), BIT(FIELD_OPEN)},
    {command_home, PLAIN, 0},
    {command_stop, PLAIN, 0},
    {command_status, PLAIN, 0},
    {command_get, PLAIN | BIT(FIELD_KEY), 0},
    {command_set, PLAIN, 0},  // plus the settings themselves
    {command_save, PLAIN, 0},
    {command_defaults, PLAIN, 0},
};
#define COMMAND_COUNT (sizeof(command_specs) / sizeof(command_specs[0]))

static field find_field(const char *text, uint8_t length) {
  for (uint8_t f = 0; f < FIELD_COUNT; f++) {
    if (flash_equals(text, length, flash_pointer(&field_names[f]))) return (field)f;
  }
  return FIELD_NONE;
}

// The number fields x, y, z, pitch, speed (in field order): where they go and their range.
typedef struct {
  uint8_t offset;  // in proto_request
  uint8_t has;     // PROTO_HAS_* bit, 0 for x and y
  float low, high;
} number_field;

static const number_field number_fields[FIELD_SPEED - FIELD_X + 1] FLASH_ATTR = {
    {offsetof(proto_request, x), 0, -PROTO_COORD_LIMIT, PROTO_COORD_LIMIT},
    {offsetof(proto_request, y), 0, -PROTO_COORD_LIMIT, PROTO_COORD_LIMIT},
    {offsetof(proto_request, z), PROTO_HAS_Z, -PROTO_COORD_LIMIT, PROTO_COORD_LIMIT},
    {offsetof(proto_request, pitch), PROTO_HAS_PITCH, -PROTO_PITCH_LIMIT, PROTO_PITCH_LIMIT},
    {offsetof(proto_request, speed), PROTO_HAS_SPEED, PROTO_SPEED_MIN, PROTO_SPEED_MAX},
};

// ---- parsing ----
//
// One pass over the line with a bounded cursor, no token array: the top-level pairs are
// noted as slices of the line, nested values are only checked for well-formedness.
// Tokens are still counted (every string, primitive, object and array, as a jsmn
// parser would), so a line needing more than PROTO_MAX_TOKENS is refused as before.

#if PROTO_MAX_TOKENS > 32
#error "PROTO_MAX_TOKENS bounds the nesting depth, which is kept in 32 bits"
#endif

typedef enum : uint8_t { VALUE_STRING = 0, VALUE_PRIMITIVE, VALUE_NESTED } value_kind;

typedef struct {
  proto_slice key;    // without its quotes
  proto_slice value;  // a string's without its quotes
  uint8_t kind;       // value_kind
  uint8_t field;
} parsed_pair;

#define MAX_PAIRS (PROTO_MAX_TOKENS / 2)

// The line being parsed and its pairs: file-local like the rest of the module's state
// (on the stack, beyond the AVR's 64-byte frame reach, every access cost three words).
static const char *scan_line;
static uint8_t scan_position, scan_end;
static uint8_t scan_tokens;
static parsed_pair pairs[MAX_PAIRS];
static uint8_t pair_count;

// Past the end the cursor sees '\0', which no rule accepts.
static char peek(void) { return scan_position < scan_end ? scan_line[scan_position] : '\0'; }

static void skip_blanks(void) {
  while (peek() == ' ' || peek() == '\t') scan_position++;
}

// Blanks, then `c`.
static bool take(char c) {
  skip_blanks();
  if (peek() != c) return false;
  scan_position++;
  return true;
}

static bool count_token(void) { return ++scan_tokens <= PROTO_MAX_TOKENS; }

static bool is_hex(char c) { return is_digit(c) || ((c | 0x20) >= 'a' && (c | 0x20) <= 'f'); }

static bool is_escape(char c) {
  for (const char *e = FLASH_STR("\"\\/bfnrtu"); flash_char(e) != '\0'; e++) {
    if (flash_char(e) == c) return true;
  }
  return false;
}

static const char *slice_text(proto_slice slice) { return scan_line + slice.start; }

// Out of line: LTO copies it into every caller otherwise.
__attribute__((noinline)) static bool slice_is(proto_slice slice, const char *flash_text) {
  return flash_equals(slice_text(slice), slice.length, flash_text);
}

static bool slice_number(proto_slice slice, float *number, int32_t *integer) {
  return parse_number(slice_text(slice), slice.length, number, integer);
}

static bool scan_string(proto_slice *slice) {
  if (!take('"') || !count_token()) return false;
  slice->start = scan_position;
  for (;;) {
    char c = peek();
    if (c == '\0') return false;
    scan_position++;
    if (c == '"') break;
    if (c != '\\') continue;
    c = peek();
    scan_position++;
    if (!is_escape(c)) return false;
    if (c == 'u') {
      for (uint8_t i = 0; i < 4; i++, scan_position++) {
        if (!is_hex(peek())) return false;
      }
    }
  }
  slice->length = (uint8_t)(scan_position - 1 - slice->start);
  return true;
}

// true, false, null or a number, ended by a blank or a structural character.
static bool scan_primitive(proto_slice *slice) {
  if (!count_token()) return false;
  skip_blanks();
  slice->start = scan_position;
  for (char c = peek(); c != '\0' && c != ' ' && c != '\t' && c != ',' && c != ':' && c != ']' && c != '}';
       c = peek()) {
    scan_position++;
  }
  slice->length = (uint8_t)(scan_position - slice->start);
  float number;
  int32_t integer;
  return primitive_is_literal(slice_text(*slice), slice->length) || slice_number(*slice, &number, &integer);
}

static bool same_text(proto_slice a, proto_slice b) {
  return a.length == b.length && memcmp(slice_text(a), slice_text(b), a.length) == 0;
}

// A member's key and its colon; the top-level object's keys open a pair.
static bool scan_key(uint8_t depth) {
  proto_slice nested_key;
  if (depth == 1 && pair_count >= MAX_PAIRS) return false;
  return scan_string(depth == 1 ? &pairs[pair_count].key : &nested_key) && take(':');
}

// A top-level value is complete: its pair is kept unless the key came before.
static bool close_pair(void) {
  parsed_pair *pair = &pairs[pair_count];
  if (pair->kind == VALUE_NESTED) pair->value.length = (uint8_t)(scan_position - pair->value.start);
  for (uint8_t k = 0; k < pair_count; k++) {
    if (same_text(pairs[k].key, pair->key)) return false;
  }
  pair->field = (uint8_t)find_field(slice_text(pair->key), pair->key.length);
  pair_count++;
  return true;
}

// The line: one object alone, its pairs noted. Values of any depth are walked without
// recursion: one bit per open level (1: object) says which character closes it and
// whether its members have keys.
static proto_status scan_object(void) {
  pair_count = 0;
  skip_blanks();
  if (peek() != '{') return PROTO_BAD_JSON;
  uint32_t levels = 0;
  uint8_t depth = 0;
  for (;;) {
    skip_blanks();
    char c = peek();
    parsed_pair *pair = &pairs[pair_count];
    if (depth == 1) {
      pair->value.start = scan_position;
      pair->kind = c == '"' ? VALUE_STRING : (c == '{' || c == '[') ? VALUE_NESTED : VALUE_PRIMITIVE;
    }
    proto_slice scalar;
    if (c == '{' || c == '[') {
      if (!count_token()) return PROTO_BAD_JSON;
      scan_position++;
      bool object = c == '{';
      if (!take(object ? '}' : ']')) {
        levels = levels << 1 | (object ? 1u : 0u);
        depth++;
        if (object && !scan_key(depth)) return PROTO_BAD_JSON;
        continue;
      }
    } else if (!(c == '"' ? scan_string(&scalar) : scan_primitive(&scalar))) {
      return PROTO_BAD_JSON;
    } else if (depth == 1) {
      pair->value = scalar;
    }
    // A value is complete: the next member, or the end of its containers.
    for (;;) {
      if (depth == 0) {
        skip_blanks();
        return scan_position == scan_end ? PROTO_OK : PROTO_BAD_JSON;
      }
      if (depth == 1 && !close_pair()) return PROTO_BAD_JSON;
      bool object = levels & 1u;
      if (take(',')) {
        if (object && !scan_key(depth)) return PROTO_BAD_JSON;
        break;
      }
      if (!take(object ? '}' : ']')) return PROTO_BAD_JSON;
      levels >>= 1;
      depth--;
    }
  }
}

// Out of line: LTO copies it into every caller otherwise.
__attribute__((noinline)) static bool pair_number(const parsed_pair *pair, float *number,
                                                  int32_t *integer) {
  return pair->kind == VALUE_PRIMITIVE && slice_number(pair->value, number, integer);
}

static proto_status read_command(const parsed_pair *pair, proto_request *request) {
  if (pair->kind != VALUE_STRING) return PROTO_BAD_VALUE;
  for (uint8_t c = 1; c < COMMAND_COUNT; c++) {
    if (slice_is(pair->value, flash_pointer(&command_specs[c].name))) {
      request->command = (proto_command)c;
      return PROTO_OK;
    }
  }
  return PROTO_UNKNOWN_COMMAND;
}

static proto_status read_field(const parsed_pair *pair, proto_request *request) {
  uint8_t which = pair->field;
  if (which >= FIELD_X && which <= FIELD_SPEED) {
    number_field spec;
    flash_copy(&spec, &number_fields[which - FIELD_X], sizeof(spec));
    float number;
    int32_t integer;
    if (!pair_number(pair, &number, &integer)) return PROTO_BAD_VALUE;
    if (!(number >= spec.low && number <= spec.high)) return PROTO_BAD_VALUE;  // NaN fails too
    memcpy((char *)request + spec.offset, &number, sizeof(number));
    request->has |= spec.has;
    return PROTO_OK;
  }
  if (which == FIELD_OPEN) {
    bool yes = slice_is(pair->value, FLASH_STR("true"));
    if (pair->kind != VALUE_PRIMITIVE || (!yes && !slice_is(pair->value, FLASH_STR("false")))) {
      return PROTO_BAD_VALUE;
    }
    request->open = yes;
    return PROTO_OK;
  }
  if (which == FIELD_KEY) {
    if (pair->kind != VALUE_STRING) return PROTO_BAD_VALUE;
    request->has |= PROTO_HAS_KEY;
    request->key = pair->value;
  }
  return PROTO_OK;  // cmd and id were read before
}

static proto_status read_setting(const parsed_pair *pair, proto_request *request) {
  float number;
  int32_t integer;
  if (!pair_number(pair, &number, &integer) || !isfinite(number)) return PROTO_BAD_VALUE;
  if (request->setting_count >= PROTO_MAX_SETTINGS) return PROTO_BAD_VALUE;
  proto_setting *setting = &request->settings[request->setting_count++];
  setting->name = pair->key;
  setting->value = number;
  return PROTO_OK;
}

// Brackets framing: <...> is {...}. Leading and trailing blanks are ignored.
static proto_status unframe(char *line, uint8_t length, uint8_t *first, uint8_t *last) {
  uint8_t begin = 0, end = length;
  while (begin < end && (line[begin] == ' ' || line[begin] == '\t')) begin++;
  while (end > begin && (line[end - 1] == ' ' || line[end - 1] == '\t')) end--;
  if (begin == end) return PROTO_BAD_JSON;
  if (line[begin] == '<') {
    if (line[end - 1] != '>' || end - begin < 2) return PROTO_BAD_JSON;
    line[begin] = '{';
    line[end - 1] = '}';
  }
  *first = begin;
  *last = end;
  return PROTO_OK;
}

__attribute__((noinline)) proto_status proto_parse(char *line, uint8_t length,
                                                   proto_request *request) {
  memset(request, 0, sizeof(*request));
  scan_line = line;
  scan_tokens = 0;
  proto_status status = unframe(line, length, &scan_position, &scan_end);
  if (status != PROTO_OK) return status;
  status = scan_object();
  if (status != PROTO_OK) return status;

  // The id first, so that every later error can still be echoed with it; then the
  // command, which decides what the other keys may be.
  proto_status id_status = PROTO_OK, command_status = PROTO_OK;
  for (uint8_t k = 0; k < pair_count; k++) {
    if (pairs[k].field == FIELD_ID) {
      float number;
      request->has_id = pair_number(&pairs[k], &number, &request->id) && request->id >= 0;
      if (!request->has_id) id_status = PROTO_BAD_VALUE;
    } else if (pairs[k].field == FIELD_CMD) {
      command_status = read_command(&pairs[k], request);
    }
  }
  if (command_status != PROTO_OK) return command_status;
  if (id_status != PROTO_OK) return id_status;

  command_spec spec;
  flash_copy(&spec, &command_specs[request->command], sizeof(spec));
  bool is_set = request->command == PROTO_CMD_SET;
  uint16_t seen = 0;
  for (uint8_t k = 0; k < pair_count; k++) {
    uint8_t which = pairs[k].field;
    if (is_set && which != FIELD_CMD && which != FIELD_ID) {
      status = read_setting(&pairs[k], request);
    } else if (which == FIELD_NONE || !(spec.fields & BIT(which))) {
      status = PROTO_UNKNOWN_KEY;
    } else {
      seen |= BIT(which);
      status = read_field(&pairs[k], request);
    }
    if (status != PROTO_OK) return status;
  }
  if ((seen & spec.required) != spec.required) return PROTO_MISSING_VALUE;
  if (is_set && request->setting_count == 0) return PROTO_MISSING_VALUE;
  return PROTO_OK;
}
