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
// jsmn splits the line into at most PROTO_MAX_TOKENS tokens (every string, primitive,
// object and array is one). Even in strict mode it leaves to its caller much of what
// JSON says between and inside the tokens: separators (`{"x" 1}`, `[1,]`, `{"z"::3}`),
// a primitive's spelling (`tru`, `1.2.3`), a key having exactly one value, blanks other
// than space and tab. tokens_form_json() checks those on every level, so a nested value
// that is not JSON is refused as well, though only the top-level keys are used.

#ifndef JSMN_PARENT_LINKS
#error "the token walk follows jsmn's parent links: build with -DJSMN_PARENT_LINKS"
#endif

typedef struct {
  const char *line;
  const jsmntok_t *tokens;
  int count;
} parsed_line;

// Where a token's text begins and ends in the line, a string's quotes included.
static int token_begin(const jsmntok_t *token) {
  return token->type == JSMN_STRING ? token->start - 1 : token->start;
}
static int token_after(const jsmntok_t *token) {
  return token->type == JSMN_STRING ? token->end + 1 : token->end;
}

static bool is_container(const jsmntok_t *token) {
  return token->type == JSMN_OBJECT || token->type == JSMN_ARRAY;
}

static proto_slice token_slice(const jsmntok_t *token) {
  proto_slice slice = {(uint8_t)token->start, (uint8_t)(token->end - token->start)};
  return slice;
}

// Out of line: LTO copies it into every caller otherwise.
__attribute__((noinline)) static bool token_is(const parsed_line *parsed, const jsmntok_t *token,
                                               const char *flash_text) {
  return flash_equals(parsed->line + token->start, (uint8_t)(token->end - token->start), flash_text);
}

// A number value; `integer` as parse_number() gives it.
__attribute__((noinline)) static bool token_number(const parsed_line *parsed, const jsmntok_t *token,
                                                   float *number, int32_t *integer) {
  return token->type == JSMN_PRIMITIVE &&
         parse_number(parsed->line + token->start, (uint8_t)(token->end - token->start), number, integer);
}

// The text between two tokens: blanks, and `separator` once unless it is '\0'.
static bool gap_is(const char *line, int from, int to, char separator) {
  if (from > to) return false;
  bool seen = separator == '\0';
  for (; from < to; from++) {
    char c = line[from];
    if (c == separator && !seen) {
      seen = true;
    } else if (c != ' ' && c != '\t') {
      return false;
    }
  }
  return seen;
}

static bool same_key(const parsed_line *parsed, const jsmntok_t *a, const jsmntok_t *b) {
  int length = a->end - a->start;
  return length == b->end - b->start && memcmp(parsed->line + a->start, parsed->line + b->start, length) == 0;
}

// One token against what JSON allows there: an object holds keys with one value each,
// nothing else has a value attached, primitives are literals or numbers, and no
// top-level key comes twice.
static bool token_fits(const parsed_line *parsed, int index) {
  const jsmntok_t *token = &parsed->tokens[index];
  const jsmntok_t *parent = &parsed->tokens[token->parent];
  bool key = parent->type == JSMN_OBJECT;
  if (key && token->type != JSMN_STRING) return false;
  if (!is_container(token) && token->size != (key ? 1 : 0)) return false;
  float number;
  int32_t integer;
  if (token->type == JSMN_PRIMITIVE &&
      !primitive_is_literal(parsed->line + token->start, (uint8_t)(token->end - token->start)) &&
      !token_number(parsed, token, &number, &integer)) {
    return false;
  }
  if (key && token->parent == 0) {
    for (int other = 1; other < index; other++) {
      if (parsed->tokens[other].parent == 0 && same_key(parsed, &parsed->tokens[other], token)) return false;
    }
  }
  return true;
}

// Walks the tokens in line order with a cursor just past the last complete value (or
// an opening bracket), and checks the text from there to every next token and every
// closing bracket. jsmn gives parents lower indices than their children, so the walk
// up from the previous token to the next one's parent ends.
__attribute__((noinline)) static bool tokens_form_json(const parsed_line *parsed) {
  const jsmntok_t *tokens = parsed->tokens;
  int cursor = tokens[0].start + 1;
  for (int index = 1; index <= parsed->count; index++) {
    int parent = index < parsed->count ? tokens[index].parent : -1;
    // Close the containers that ended before this token.
    int done = index - 1;
    for (; done > parent; done = tokens[done].parent) {
      if (!is_container(&tokens[done])) continue;
      if (!gap_is(parsed->line, cursor, tokens[done].end - 1, '\0')) return false;
      cursor = tokens[done].end;
    }
    if (done != parent) return false;
    if (index == parsed->count) return true;
    if (parent < 0) return false;  // a second top-level value

    const jsmntok_t *token = &tokens[index];
    char separator = tokens[parent].type == JSMN_STRING ? ':' : index == parent + 1 ? '\0' : ',';
    if (!gap_is(parsed->line, cursor, token_begin(token), separator) || !token_fits(parsed, index)) {
      return false;
    }
    cursor = is_container(token) ? token->start + 1 : token_after(token);
  }
  return false;  // not reached: the loop returns once past the last token
}

// Out of line: inlined, jsmn reaches the token array through the parse function's frame,
// which costs more flash than the call.
__attribute__((noinline)) static int tokenize(const char *line, uint8_t end, jsmntok_t *tokens) {
  jsmn_parser parser;
  jsmn_init(&parser);
  return jsmn_parse(&parser, line, end, tokens, PROTO_MAX_TOKENS);
}

static proto_status read_command(const parsed_line *parsed, const jsmntok_t *value,
                                 proto_request *request) {
  if (value->type != JSMN_STRING) return PROTO_BAD_VALUE;
  for (uint8_t c = 1; c < COMMAND_COUNT; c++) {
    if (token_is(parsed, value, flash_pointer(&command_specs[c].name))) {
      request->command = (proto_command)c;
      return PROTO_OK;
    }
  }
  return PROTO_UNKNOWN_COMMAND;
}

static proto_status read_field(const parsed_line *parsed, uint8_t which, const jsmntok_t *value,
                               proto_request *request) {
  if (which >= FIELD_X && which <= FIELD_SPEED) {
    number_field spec;
    flash_copy(&spec, &number_fields[which - FIELD_X], sizeof(spec));
    float number;
    int32_t integer;
    if (!token_number(parsed, value, &number, &integer)) return PROTO_BAD_VALUE;
    if (!(number >= spec.low && number <= spec.high)) return PROTO_BAD_VALUE;  // NaN fails too
    memcpy((char *)request + spec.offset, &number, sizeof(number));
    request->has |= spec.has;
    return PROTO_OK;
  }
  if (which == FIELD_OPEN) {
    bool yes = token_is(parsed, value, FLASH_STR("true"));
    if (value->type != JSMN_PRIMITIVE || (!yes && !token_is(parsed, value, FLASH_STR("false")))) {
      return PROTO_BAD_VALUE;
    }
    request->open = yes;
    return PROTO_OK;
  }
  if (which == FIELD_KEY) {
    if (value->type != JSMN_STRING) return PROTO_BAD_VALUE;
    request->has |= PROTO_HAS_KEY;
    request->key = token_slice(value);
  }
  return PROTO_OK;  // cmd and id were read before
}

static proto_status read_setting(const parsed_line *parsed, const jsmntok_t *key,
                                 proto_request *request) {
  float number;
  int32_t integer;
  if (!token_number(parsed, key + 1, &number, &integer) || !isfinite(number)) return PROTO_BAD_VALUE;
  if (request->setting_count >= PROTO_MAX_SETTINGS) return PROTO_BAD_VALUE;
  proto_setting *setting = &request->settings[request->setting_count++];
  setting->name = token_slice(key);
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

  // Token offsets count from the line's first byte, as the request's slices do.
  jsmntok_t tokens[PROTO_MAX_TOKENS];
  parsed_line parsed = {line, tokens, tokenize(line, end, tokens)};
  if (parsed.count <= 0 || tokens[0].type != JSMN_OBJECT || tokens[0].start != begin ||
      tokens[0].end != end || !tokens_form_json(&parsed)) {
    return PROTO_BAD_JSON;
  }

  // The top-level keys are the tokens whose parent is the object; a value follows
  // its key. The id first, so that every later error can still be echoed with it;
  // then the command, which decides what the other keys may be.
  proto_status id_status = PROTO_OK, command_status = PROTO_OK;
  for (int k = 1; k < parsed.count; k++) {
    if (tokens[k].parent != 0) continue;
    field which = find_field(line + tokens[k].start, (uint8_t)(tokens[k].end - tokens[k].start));
    if (which == FIELD_ID) {
      float number;
      request->has_id = token_number(&parsed, &tokens[k + 1], &number, &request->id) && request->id >= 0;
      if (!request->has_id) id_status = PROTO_BAD_VALUE;
    } else if (which == FIELD_CMD) {
      command_status = read_command(&parsed, &tokens[k + 1], request);
    }
  }
  if (command_status != PROTO_OK) return command_status;
  if (id_status != PROTO_OK) return id_status;

  command_spec spec;
  flash_copy(&spec, &command_specs[request->command], sizeof(spec));
  bool is_set = request->command == PROTO_CMD_SET;
  uint16_t seen = 0;
  for (int k = 1; k < parsed.count; k++) {
    if (tokens[k].parent != 0) continue;
    uint8_t which = (uint8_t)find_field(line + tokens[k].start, (uint8_t)(tokens[k].end - tokens[k].start));
    if (is_set && which != FIELD_CMD && which != FIELD_ID) {
      status = read_setting(&parsed, &tokens[k], request);
    } else if (which == FIELD_NONE || !(spec.fields & BIT(which))) {
      status = PROTO_UNKNOWN_KEY;
    } else {
      seen |= BIT(which);
      status = read_field(&parsed, which, &tokens[k + 1], request);
    }
    if (status != PROTO_OK) return status;
  }
  if ((seen & spec.required) != spec.required) return PROTO_MISSING_VALUE;
  if (is_set && request->setting_count == 0) return PROTO_MISSING_VALUE;
  return PROTO_OK;
}
