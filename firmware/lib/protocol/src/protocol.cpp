#include "protocol.h"

// The only translation unit that includes jsmn.h (JSMN_STATIC): from PlatformIO's
// lib_deps, or Debian's libjsmn-dev in the offline builds.
#include <jsmn.h>
#include <math.h>
#include <stddef.h>
#include <string.h>

#include "flashstr.h"

// ---- word lists ----
//
// Each list is one flash string of NUL-terminated words, ended by an empty word; a
// word's index in its list is the enum value it names.

// Indexed by proto_status.
static const char status_words[] FLASH_ATTR =
    "ok\0bad_json\0line_too_long\0unknown_command\0unknown_key\0missing_value\0bad_value\0"
    "unreachable\0busy\0eeprom\0pwm_fault\0";

// Indexed by proto_command - 1 (a move has no word).
static const char command_words[] FLASH_ATTR = "pick\0grip\0home\0stop\0status\0get\0set\0save\0defaults\0";

// The keys a request line may hold, in field order.
typedef enum : uint8_t {
  FIELD_X = 0,  // x .. speed are the request's consecutive floats, in this order
  FIELD_Y,
  FIELD_Z,
  FIELD_PITCH,
  FIELD_SPEED,
  FIELD_OPEN,
  FIELD_KEY,
  FIELD_CMD,  // cmd and id are taken by every command and read first
  FIELD_ID,
  FIELD_NONE
} field;
static const char field_words[] FLASH_ATTR = "x\0y\0z\0pitch\0speed\0open\0key\0cmd\0id\0";

static const char literal_words[] FLASH_ATTR = "true\0false\0null\0";

#define BIT(field) (1u << (field))
#define REQUIRED (BIT(FIELD_X) | BIT(FIELD_Y) | BIT(FIELD_OPEN))  // when the command takes them

// The keys each command takes besides cmd and id (indexed by proto_command); those of
// them in REQUIRED must be given.
static const uint8_t command_fields[] FLASH_ATTR = {
    BIT(FIELD_X) | BIT(FIELD_Y) | BIT(FIELD_Z) | BIT(FIELD_PITCH) | BIT(FIELD_SPEED),  // move
    BIT(FIELD_X) | BIT(FIELD_Y) | BIT(FIELD_Z),                                        // pick
    BIT(FIELD_OPEN),                                                                   // grip
    0, 0, 0,                                                                           // home stop status
    BIT(FIELD_KEY),                                                                    // get
    0, 0, 0,  // set (the settings themselves), save, defaults
};

// The index of the RAM bytes text[0..length) in a word list, or the number of words.
__attribute__((noinline)) static uint8_t word_index(const char *text, uint8_t length, const char *words) {
  uint8_t index = 0;
  for (; flash_char(words) != '\0'; index++) {
    if (flash_equals(text, length, words)) break;
    while (flash_char(words++) != '\0') {
    }
  }
  return index;
}

const char *proto_status_name(proto_status status) {
  if ((uint8_t)status >= PROTO_STATUS_COUNT) status = PROTO_BAD_VALUE;
  const char *word = status_words;
  for (; status != 0; status = (proto_status)(status - 1)) {
    while (flash_char(word++) != '\0') {
    }
  }
  return word;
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

static bool is_digit(char c) { return (uint8_t)(c - '0') < 10u; }
static bool is_blank(char c) { return c == ' ' || c == '\t'; }

// Strict JSON number grammar: -?(0|[1-9][0-9]*)(\.[0-9]+)?([eE][+-]?[0-9]+)?
// The digits are gathered in an integer (the first 10, enough for every id; later ones
// only scale) and converted once, then scaled by one power of ten. Overflow yields
// infinity, which every range check refuses. `integer` gets the value when it is a
// plain non-negative integer that fits an int32 (ids), else -1.
__attribute__((noinline)) static bool parse_number(const char *text, uint8_t length, float *value,
                                                   int32_t *integer) {
  const char *end = text + length;
  bool negative = length != 0 && *text == '-';
  text += negative;
  if (text + 1 < end && *text == '0' && is_digit(text[1])) return false;
  const char *run = text;  // where the current run of digits began
  uint32_t digits = 0;
  int16_t exponent = 0;
  bool fraction = false;
  for (; text < end; text++) {
    char c = *text;
    if (c == '.' && !fraction) {
      if (text == run) return false;
      fraction = true;
      run = text + 1;
    } else if (!is_digit(c)) {
      break;
    } else if (digits <= 214748364u) {
      digits = digits * 10u + (uint8_t)(c - '0');
      exponent -= fraction;
    } else {
      exponent += !fraction;
    }
  }
  if (text == run) return false;
  bool plain = !negative && !fraction && text == end && exponent == 0;
  if (text < end) {  // only an exponent may follow
    if ((*text++ | 0x20) != 'e') return false;
    bool exponent_negative = false;
    if (text < end && (*text == '-' || *text == '+')) exponent_negative = *text++ == '-';
    run = text;
    int16_t written = 0;
    for (; text < end; text++) {
      if (!is_digit(*text)) return false;
      if (written < 100) written = (int16_t)(written * 10 + (*text - '0'));
    }
    if (text == run) return false;
    exponent = (int16_t)(exponent + (exponent_negative ? -written : written));
  }
  *integer = plain && digits <= (uint32_t)PROTO_ID_MAX ? (int32_t)digits : -1;
  float number = (float)digits;
  if (digits != 0) {
    float scale = 1.0f;
    for (int16_t n = exponent < 0 ? -exponent : exponent; n > 0; n--) scale *= 10.0f;  // inf past 1e38
    number = exponent < 0 ? number / scale : number * scale;
  }
  *value = negative ? -number : number;
  return true;
}

// A primitive as JSON spells it: a number or a literal.
static bool primitive_is_json(const char *text, uint8_t length) {
  float number;
  int32_t integer;
  return word_index(text, length, literal_words) < 3 || parse_number(text, length, &number, &integer);
}

// ---- syntax ----
//
// jsmn leaves to its caller much of what JSON says between and inside the tokens:
// separators (`{"x" 1}`, `[1,]`, `{"z"::3}`), a primitive's spelling (`tru`, `1.2.3`), a
// key having exactly one value, blanks other than space and tab. So the line is first
// checked as JSON here, character by character, on every level (a nested value that
// is not JSON is refused as well, though only the top-level keys are used); jsmn then
// checks escapes and bracket pairs and cuts the line into tokens.

typedef enum : uint8_t {
  EXPECT_VALUE,        // after ':' or an array's ','
  EXPECT_VALUE_OR_END, // after '['
  EXPECT_KEY,          // after an object's ','
  EXPECT_KEY_OR_END,   // after '{'
  EXPECT_COLON,        // after a key
  EXPECT_NEXT          // after a value: ',' or the end of its container
} expect;

__attribute__((noinline)) static bool line_is_json(const char *text, const char *end) {
  uint32_t objects = 0;  // one bit per open container, innermost lowest: 1 = object
  uint8_t depth = 0;
  expect state = EXPECT_VALUE;
  for (; text < end; text++) {
    char c = *text;
    if (is_blank(c)) continue;
    if (state == EXPECT_COLON) {
      if (c != ':') return false;
      state = EXPECT_VALUE;
      continue;
    }
    bool in_object = objects & 1u;
    if ((state == EXPECT_NEXT || state == EXPECT_VALUE_OR_END || state == EXPECT_KEY_OR_END) && depth != 0 &&
        c == (in_object ? '}' : ']')) {
      objects >>= 1;
      depth--;
      state = EXPECT_NEXT;
      continue;
    }
    if (state == EXPECT_NEXT) {
      if (c != ',' || depth == 0) return false;
      state = in_object ? EXPECT_KEY : EXPECT_VALUE;
      continue;
    }
    bool key = state >= EXPECT_KEY;
    if (c == '"') {
      do {
        if (*text == '\\') text++;
        if (++text >= end) return false;
      } while (*text != '"');
      state = key ? EXPECT_COLON : EXPECT_NEXT;
      continue;
    }
    if (key) return false;
    if (c == '{' || c == '[') {
      if (++depth > 31) return false;
      objects = objects << 1 | (c == '{');
      state = c == '{' ? EXPECT_KEY_OR_END : EXPECT_VALUE_OR_END;
      continue;
    }
    const char *primitive = text;
    while (text < end && !is_blank(*text) && *text != ',' && *text != ']' && *text != '}') text++;
    if (!primitive_is_json(primitive, (uint8_t)(text - primitive))) return false;
    text--;
    state = EXPECT_NEXT;
  }
  return state == EXPECT_NEXT && depth == 0;
}

// ---- tokens ----

// Marks the top-level keys (size then holds the key's field).
#define TOP_KEY ((jsmntype_t)0)

// Out of line: inlined, jsmn reaches the token array through the parse function's frame,
// which costs more flash than the call.
__attribute__((noinline)) static int tokenize(const char *line, uint8_t end, jsmntok_t *tokens) {
  jsmn_parser parser;
  jsmn_init(&parser);
  return jsmn_parse(&parser, line, end, tokens, PROTO_MAX_TOKENS);
}

static proto_slice token_slice(const jsmntok_t *token) {
  proto_slice slice = {(uint8_t)token->start, (uint8_t)(token->end - token->start)};
  return slice;
}

// A number value; `integer` as parse_number() gives it.
__attribute__((noinline)) static bool token_number(const char *line, const jsmntok_t *token, float *number,
                                                   int32_t *integer) {
  return token->type == JSMN_PRIMITIVE &&
         parse_number(line + token->start, (uint8_t)(token->end - token->start), number, integer);
}

// The walk over the tokens of a line that is JSON (line_is_json()); out of line, with
// the token array in its caller's frame, so that its own locals stay within reach of
// the AVR's short frame-pointer offsets.
__attribute__((noinline)) static proto_status read_request(const char *line, uint8_t end, jsmntok_t *tokens,
                                                           proto_request *request) {
  // Token offsets count from the line's first byte, as the request's slices do.
  int count = tokenize(line, end, tokens);
  if (count <= 0) return PROTO_BAD_JSON;
  jsmntok_t *last = tokens + count;

  // The top-level keys are the tokens beyond the end of the previous top-level value; a
  // value follows its key. First the id, so that every later error can still be echoed
  // with it, and the command, which decides what the other keys may be.
  proto_status command_status = PROTO_OK;
  bool id_given = false;
  int after = 0;
  for (jsmntok_t *key = tokens + 1; key < last; key++) {
    if (key->start <= after) continue;  // a value, or inside one
    jsmntok_t *value = key + 1;
    after = value->end;
    uint8_t key_length = (uint8_t)(key->end - key->start);
    for (const jsmntok_t *other = tokens + 1; other < key; other++) {
      if (other->type == TOP_KEY && other->end - other->start == key_length &&
          memcmp(line + other->start, line + key->start, key_length) == 0) {
        request->has_id = 0;
        return PROTO_BAD_JSON;  // a top-level key given twice
      }
    }
    uint8_t which = word_index(line + key->start, key_length, field_words);
    key->type = TOP_KEY;
    key->size = which;
    if (which == FIELD_ID) {
      float number;
      id_given = true;
      request->has_id = token_number(line, value, &number, &request->id) && request->id >= 0;
    } else if (which == FIELD_CMD) {
      command_status = PROTO_BAD_VALUE;
      if (value->type == JSMN_STRING) {
        uint8_t command = word_index(line + value->start, (uint8_t)(value->end - value->start), command_words);
        command_status = PROTO_UNKNOWN_COMMAND;
        if (command < PROTO_CMD_DEFAULTS) {
          request->command = (proto_command)(command + 1);
          command_status = PROTO_OK;
        }
      }
    }
  }
  if (command_status != PROTO_OK) return command_status;
  if (id_given && !request->has_id) return PROTO_BAD_VALUE;

  uint8_t fields = flash_byte(&command_fields[request->command]);
  bool is_set = request->command == PROTO_CMD_SET;
  uint8_t seen = 0;
  for (const jsmntok_t *key = tokens + 1; key < last; key++) {
    const jsmntok_t *value = key + 1;
    if (key->type != TOP_KEY) continue;
    uint8_t which = (uint8_t)key->size;
    if (which == FIELD_CMD || which == FIELD_ID) continue;  // read above
    float number;
    int32_t integer;
    if (is_set) {
      if (!token_number(line, value, &number, &integer) || !isfinite(number) ||
          request->setting_count >= PROTO_MAX_SETTINGS) {
        return PROTO_BAD_VALUE;
      }
      proto_setting *setting = &request->settings[request->setting_count++];
      setting->name = token_slice(key);
      setting->value = number;
      continue;
    }
    if (!(fields & (uint8_t)BIT(which))) return PROTO_UNKNOWN_KEY;
    seen |= (uint8_t)BIT(which);
    if (which == FIELD_OPEN) {
      uint8_t literal = word_index(line + value->start, (uint8_t)(value->end - value->start), literal_words);
      if (value->type != JSMN_PRIMITIVE || literal > 1) return PROTO_BAD_VALUE;
      request->open = literal == 0;
    } else if (which == FIELD_KEY) {
      if (value->type != JSMN_STRING) return PROTO_BAD_VALUE;
      request->has |= PROTO_HAS_KEY;
      request->key = token_slice(value);
    } else {  // x .. speed
      float high = which <= FIELD_Z ? PROTO_COORD_LIMIT : which == FIELD_PITCH ? PROTO_PITCH_LIMIT : PROTO_SPEED_MAX;
      float low = which == FIELD_SPEED ? PROTO_SPEED_MIN : -high;
      if (!token_number(line, value, &number, &integer) || !(number >= low && number <= high)) {
        return PROTO_BAD_VALUE;  // NaN fails too
      }
      (&request->x)[which] = number;
      request->has |= (uint8_t)(BIT(which) >> 2);  // PROTO_HAS_Z, _PITCH, _SPEED
    }
  }
  uint8_t required = fields & REQUIRED;
  if ((seen & required) != required) return PROTO_MISSING_VALUE;
  if (is_set && request->setting_count == 0) return PROTO_MISSING_VALUE;
  return PROTO_OK;
}

// Out of line so that its token array is gone from the stack before a command runs.
__attribute__((noinline)) proto_status proto_parse(char *line, uint8_t length, proto_request *request) {
  memset(request, 0, sizeof(*request));
  // Brackets framing: <...> is {...}. Leading and trailing blanks are ignored.
  uint8_t begin = 0, end = length;
  while (begin < end && is_blank(line[begin])) begin++;
  while (end > begin && is_blank(line[end - 1])) end--;
  if (begin == end) return PROTO_BAD_JSON;
  if (line[begin] == '<' && line[end - 1] == '>') {
    line[begin] = '{';
    line[end - 1] = '}';
  }
  if (line[begin] != '{' || !line_is_json(line + begin, line + end)) return PROTO_BAD_JSON;
  jsmntok_t tokens[PROTO_MAX_TOKENS];
  return read_request(line, end, tokens, request);
}
