#include "protocol.h"

// The only translation unit that includes jsmn.h (JSMN_STATIC): from PlatformIO's
// lib_deps, or Debian's libjsmn-dev in the offline builds.
#include <jsmn.h>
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
// The digits are gathered in an integer (exact to 9 significant digits, later ones
// only scale) and converted once. Overflow yields infinity, which every range check
// refuses. `integer` gets the value when it is a plain non-negative integer that fits
// an int32 (ids), else -1.
static bool parse_number(const char *text, uint8_t length, float *value, int32_t *integer) {
  uint8_t i = 0;
  bool negative = length > 0 && text[0] == '-';
  if (negative) i++;
  if (i >= length || !is_digit(text[i])) return false;
  if (text[i] == '0' && i + 1 < length && is_digit(text[i + 1])) return false;
  uint32_t digits = 0;
  uint8_t significant = 0;
  int16_t exponent = 0;
  bool plain = !negative;  // so far a plain integer
  bool fraction = false;
  for (; i < length; i++) {
    char c = text[i];
    if (is_digit(c)) {
      if (significant < 9 || (plain && significant < 10 && digits <= 429496729u &&
                              digits * 10u + (uint32_t)(c - '0') >= digits * 10u)) {
        if (digits != 0 || c != '0') significant++;
        digits = digits * 10u + (uint32_t)(c - '0');
        if (fraction) exponent--;
      } else {
        plain = false;
        if (!fraction) exponent++;
      }
    } else if (c == '.' && !fraction) {
      if (i + 1 >= length || !is_digit(text[i + 1])) return false;
      fraction = true;
      plain = false;
    } else {
      break;
    }
  }
  if (i < length) {  // only an exponent may follow
    if (text[i] != 'e' && text[i] != 'E') return false;
    plain = false;
    i++;
    bool exponent_negative = false;
    if (i < length && (text[i] == '+' || text[i] == '-')) {
      exponent_negative = text[i] == '-';
      i++;
    }
    if (i >= length) return false;
    int16_t written = 0;
    for (; i < length; i++) {
      if (!is_digit(text[i])) return false;
      if (written < 1000) written = (int16_t)(written * 10 + (text[i] - '0'));
    }
    exponent = (int16_t)(exponent + (exponent_negative ? -written : written));
  }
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

typedef enum {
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

typedef struct {
  const char *line;
  const jsmntok_t *tokens;
  uint8_t pair_count;
  uint8_t keys[PROTO_MAX_TOKENS / 2];    // token index of every top-level key
  uint8_t fields[PROTO_MAX_TOKENS / 2];  // and which field it names
} parsed_object;

static uint8_t token_length(const jsmntok_t *token) { return (uint8_t)(token->end - token->start); }
static const char *token_text(const parsed_object *object, const jsmntok_t *token) {
  return object->line + token->start;
}
static bool token_is(const parsed_object *object, const jsmntok_t *token, const char *flash_text) {
  return flash_equals(token_text(object, token), token_length(token), flash_text);
}

// A number value; `integer` as parse_number() gives it.
static bool value_is_number(const parsed_object *object, const jsmntok_t *value, float *number,
                            int32_t *integer) {
  if (value->type != JSMN_PRIMITIVE) return false;
  return parse_number(token_text(object, value), token_length(value), number, integer);
}

static int skip_blanks(const char *line, int position) {
  while (line[position] == ' ' || line[position] == '\t') position++;
  return position;
}

// The end of a value in the line, closing quote included.
static int value_end(const jsmntok_t *value) {
  return value->type == JSMN_STRING ? value->end + 1 : value->end;
}

// Walks the top-level pairs, checking what jsmn leaves to the caller: string keys,
// one comma between pairs and none after the last, well-formed primitives, no key
// given twice. Notes which field every key names.
static proto_status index_pairs(parsed_object *object, int token_count) {
  const jsmntok_t *tokens = object->tokens;
  const char *line = object->line;
  int index = 1;
  int position = 1;  // just after the '{'
  for (int pair = 0; pair < tokens[0].size; pair++) {
    if (index + 1 >= token_count) return PROTO_BAD_JSON;
    const jsmntok_t *key = &tokens[index];
    if (key->type != JSMN_STRING || key->size != 1) return PROTO_BAD_JSON;
    if (skip_blanks(line, position) != key->start - 1) return PROTO_BAD_JSON;
    for (uint8_t k = 0; k < object->pair_count; k++) {
      const jsmntok_t *other = &tokens[object->keys[k]];
      if (token_length(other) == token_length(key) &&
          memcmp(token_text(object, other), token_text(object, key), token_length(key)) == 0) {
        return PROTO_BAD_JSON;
      }
    }
    object->keys[object->pair_count] = (uint8_t)index;
    object->fields[object->pair_count++] = (uint8_t)find_field(token_text(object, key), token_length(key));
    const jsmntok_t *value = &tokens[index + 1];
    float ignored;
    int32_t ignored_integer;
    if (value->type == JSMN_PRIMITIVE && !primitive_is_literal(token_text(object, value), token_length(value)) &&
        !value_is_number(object, value, &ignored, &ignored_integer)) {
      return PROTO_BAD_JSON;
    }
    position = skip_blanks(line, value_end(value));
    bool last = pair + 1 == tokens[0].size;
    if (line[position] != (last ? '}' : ',')) return PROTO_BAD_JSON;
    position++;
    // Skip the value and everything nested in it.
    int next = index + 2;
    while (next < token_count && tokens[next].start < value->end) next++;
    index = next;
  }
  if (tokens[0].size == 0 && line[skip_blanks(line, 1)] != '}') return PROTO_BAD_JSON;
  return index == token_count ? PROTO_OK : PROTO_BAD_JSON;
}

static proto_status read_command(const parsed_object *object, const jsmntok_t *value,
                                 proto_request *request) {
  if (value->type != JSMN_STRING) return PROTO_BAD_VALUE;
  for (uint8_t c = 1; c < COMMAND_COUNT; c++) {
    if (token_is(object, value, flash_pointer(&command_specs[c].name))) {
      request->command = (proto_command)c;
      return PROTO_OK;
    }
  }
  return PROTO_UNKNOWN_COMMAND;
}

static proto_status read_field(const parsed_object *object, uint8_t which, const jsmntok_t *value,
                               proto_request *request) {
  if (which >= FIELD_X && which <= FIELD_SPEED) {
    number_field spec;
    flash_copy(&spec, &number_fields[which - FIELD_X], sizeof(spec));
    float number;
    int32_t integer;
    if (!value_is_number(object, value, &number, &integer)) return PROTO_BAD_VALUE;
    if (!(number >= spec.low && number <= spec.high)) return PROTO_BAD_VALUE;  // NaN fails too
    memcpy((char *)request + spec.offset, &number, sizeof(number));
    request->has |= spec.has;
    return PROTO_OK;
  }
  if (which == FIELD_OPEN) {
    bool yes = token_is(object, value, FLASH_STR("true"));
    if (value->type != JSMN_PRIMITIVE || (!yes && !token_is(object, value, FLASH_STR("false")))) {
      return PROTO_BAD_VALUE;
    }
    request->open = yes;
    return PROTO_OK;
  }
  if (which == FIELD_KEY) {
    if (value->type != JSMN_STRING) return PROTO_BAD_VALUE;
    request->has |= PROTO_HAS_KEY;
    request->key.start = (uint8_t)value->start;
    request->key.length = token_length(value);
  }
  return PROTO_OK;  // cmd and id were read before
}

static proto_status read_setting(const parsed_object *object, const jsmntok_t *key,
                                 proto_request *request) {
  float number;
  int32_t integer;
  if (!value_is_number(object, key + 1, &number, &integer) || !isfinite(number)) {
    return PROTO_BAD_VALUE;
  }
  if (request->setting_count >= PROTO_MAX_SETTINGS) return PROTO_BAD_VALUE;
  proto_setting *setting = &request->settings[request->setting_count++];
  setting->name.start = (uint8_t)key->start;
  setting->name.length = token_length(key);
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

// Out of line so that its token array is gone from the stack before a command runs.
__attribute__((noinline)) proto_status proto_parse(char *line, uint8_t length,
                                                   proto_request *request) {
  memset(request, 0, sizeof(*request));
  uint8_t begin, end;
  proto_status status = unframe(line, length, &begin, &end);
  if (status != PROTO_OK) return status;

  jsmntok_t tokens[PROTO_MAX_TOKENS];
  jsmn_parser parser;
  jsmn_init(&parser);
  int count = jsmn_parse(&parser, line + begin, end - begin, tokens, PROTO_MAX_TOKENS);
  if (count <= 0 || tokens[0].type != JSMN_OBJECT || tokens[0].start != 0 ||
      tokens[0].end != end - begin) {
    return PROTO_BAD_JSON;
  }
  parsed_object object;
  object.line = line + begin;
  object.tokens = tokens;
  object.pair_count = 0;
  status = index_pairs(&object, count);
  if (status != PROTO_OK) return status;

  // The id first, so that every later error can still be echoed with it; then the
  // command, which decides what the other keys may be.
  proto_status id_status = PROTO_OK, command_status = PROTO_OK;
  for (uint8_t k = 0; k < object.pair_count; k++) {
    const jsmntok_t *value = &tokens[object.keys[k] + 1];
    if (object.fields[k] == FIELD_ID) {
      float number;
      request->has_id = value_is_number(&object, value, &number, &request->id) && request->id >= 0;
      if (!request->has_id) id_status = PROTO_BAD_VALUE;
    } else if (object.fields[k] == FIELD_CMD) {
      command_status = read_command(&object, value, request);
    }
  }
  if (command_status != PROTO_OK) return command_status;
  if (id_status != PROTO_OK) return id_status;

  command_spec spec;
  flash_copy(&spec, &command_specs[request->command], sizeof(spec));
  uint16_t seen = 0;
  for (uint8_t k = 0; k < object.pair_count; k++) {
    const jsmntok_t *key = &tokens[object.keys[k]];
    uint8_t which = object.fields[k];
    if (request->command == PROTO_CMD_SET && which != FIELD_CMD && which != FIELD_ID) {
      status = read_setting(&object, key, request);
    } else if (which == FIELD_NONE || !(spec.fields & BIT(which))) {
      status = PROTO_UNKNOWN_KEY;
    } else {
      seen |= BIT(which);
      status = read_field(&object, which, key + 1, request);
    }
    if (status != PROTO_OK) return status;
  }
  if ((seen & spec.required) != spec.required) return PROTO_MISSING_VALUE;
  if (request->command == PROTO_CMD_SET && request->setting_count == 0) return PROTO_MISSING_VALUE;
  // Slices are relative to the line the caller holds.
  if (request->command == PROTO_CMD_SET) {
    for (uint8_t s = 0; s < request->setting_count; s++) {
      request->settings[s].name.start = (uint8_t)(request->settings[s].name.start + begin);
    }
  } else {
    request->key.start = (uint8_t)(request->key.start + begin);
  }
  return PROTO_OK;
}
