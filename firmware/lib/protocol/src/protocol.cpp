#include "protocol.h"

// The only translation unit that includes jsmn.h (JSMN_STATIC): from PlatformIO's
// lib_deps, or Debian's libjsmn-dev in the offline builds.
#include <jsmn.h>
#include <float.h>
#include <stddef.h>
#include <string.h>

#include "flashstr.h"
#include "settings.h"

// ---- word lists ----
//
// Each list is one flash string of NUL-terminated words, ended by an empty word; a
// word's index in its list is the enum value it names.

#define STATUS_WORD(id, word) word "\0"
static const char status_words[] FLASH_ATTR = PROTO_STATUSES(STATUS_WORD);
#undef STATUS_WORD

#define COMMAND_WORD(id, word, keys, required, needs, handler) word "\0"
static const char command_words[] FLASH_ATTR = PROTO_COMMANDS(COMMAND_WORD);
#undef COMMAND_WORD

// What a command takes and what of it it requires.
typedef struct {
  proto_keys keys, required;
} command_keys;
#define COMMAND_KEYS(id, word, keys, required, needs, handler) {(keys), (required)},
static const command_keys command_key_table[PROTO_COMMAND_COUNT] FLASH_ATTR = {PROTO_COMMANDS(COMMAND_KEYS)};
#undef COMMAND_KEYS

#define KEY_WORD(id, word, kind, field) word "\0"
static const char key_words[] FLASH_ATTR = PROTO_KEYS(KEY_WORD);
#undef KEY_WORD

// Where each key's value goes, and how it is read.
typedef struct {
  uint8_t kind;    // proto_kind
  uint8_t offset;  // of its field in proto_request
} key_place;
#define KEY_PLACE(id, word, kind, field) {PROTO_KIND_##kind, (uint8_t)offsetof(proto_request, field)},
static const key_place key_places[PROTO_KEY_COUNT] FLASH_ATTR = {PROTO_KEYS(KEY_PLACE)};
static_assert(PROTO_KEY_COUNT < 8 * sizeof(proto_keys), "a bit of proto_keys per key, and one for PROTO_KEY_NONE");
#undef KEY_PLACE

// The accepted range of each numeric kind, low and high, in proto_kind order.
static const float kind_ranges[][2] FLASH_ATTR = {
    {-5000.0f, 5000.0f}, {-180.0f, 180.0f}, {1.0f, 360.0f}, {500.0f, 2500.0f}, {-FLT_MAX, FLT_MAX},  // floats
    {0.0f, 15.0f}, {1.0f, 4.0f}, {0.0f, 5.0f},                                                       // whole numbers
};
static_assert(sizeof(kind_ranges) / sizeof(kind_ranges[0]) == PROTO_KIND_JOINT + 1, "a range per numeric kind");

const char proto_literals[] FLASH_ATTR = "true\0false\0null\0";

// The index of the RAM bytes text[0..length) in a word list, or the number of words.
OUT_OF_LINE static uint8_t word_index(const char *text, uint8_t length, const char *words) {
  uint8_t index = 0;
  for (; flash_char(words) != '\0'; index++, words = flash_word(words, 1)) {
    if (flash_equals(text, length, words)) break;
  }
  return index;
}

const char *proto_status_name(proto_status status) { return flash_word(status_words, status); }
const char *proto_key_name(proto_key key) { return flash_word(key_words, key); }
const char *proto_command_name(proto_command command) { return flash_word(command_words, command); }
proto_keys proto_command_keys(proto_command command) {
  return flash_word32(&command_key_table[command].keys);
}

// ---- line framing ----

// The first byte begins a new line (see proto_framer_push()); no gap is known.
void proto_framer_init(proto_framer *framer) {
  framer->event = PROTO_LINE_PENDING;
  framer->gap_ahead = 0;
  framer->after_cr = 0;
}

void proto_framer_waiting(proto_framer *framer, uint8_t waiting, uint8_t capacity) {
  if (waiting < capacity) return;
  if (!framer->gap_ahead) framer->before_first_gap = waiting;
  framer->before_last_gap = waiting;
  framer->gap_ahead = 1;
}

proto_line_event proto_framer_push(proto_framer *framer, uint8_t byte) {
  if (framer->event == PROTO_LINE_PENDING) {
    framer->length = 0;
    framer->event = PROTO_LINE_READY;
  }
  // Every byte counts towards a gap, '\r' and '\n' included: they were in the ring too.
  if (framer->gap_ahead) {
    if (framer->before_first_gap == 0) {
      framer->event = PROTO_LINE_OVERRUN;
    } else {
      framer->before_first_gap--;
    }
    if (framer->before_last_gap-- == 0) framer->gap_ahead = 0;
  }
  // LF, CR and CRLF each end a line: an LF right after a CR ends nothing (the CR did).
  bool after_cr = framer->after_cr;
  framer->after_cr = byte == '\r';
  if (byte == '\n' && after_cr) {
    // The CR already ended the line: this LF is not the start of a new one.
    if (framer->event == PROTO_LINE_READY && framer->length == 0) framer->event = PROTO_LINE_PENDING;
    return PROTO_LINE_PENDING;
  }
  if (byte == '\r' || byte == '\n') {
    framer->line[framer->length] = '\0';
    proto_line_event event = (proto_line_event)framer->event;
    framer->event = PROTO_LINE_PENDING;
    return event;
  }
  // A line that lost bytes is reported as that alone: its length and content are not its own.
  bool overrun = framer->event == PROTO_LINE_OVERRUN;
  if (framer->length >= PROTO_LINE_MAX) {  // from then on every byte up to the ending lands here
    if (!overrun) framer->event = PROTO_LINE_OVERFLOW;
    return PROTO_LINE_PENDING;
  }
  if (byte == 0 && !overrun) framer->event = PROTO_LINE_BINARY;
  framer->line[framer->length++] = (char)byte;
  return PROTO_LINE_PENDING;
}

// ---- values ----

static bool is_blank(char c) { return c == ' ' || c == '\t'; }

// Strict JSON number grammar: -?(0|[1-9][0-9]*)(\.[0-9]+)?([eE][+-]?[0-9]+)?, walked as
// a state machine, one character at a time. The digits are gathered in an integer (the
// first 10, enough for every id; later ones only scale) and converted once, then scaled
// by one power of ten. Overflow yields infinity, which every range check refuses.
// `integer` gets the value when it is a plain non-negative integer that fits an int32
// (ids), else -1.
enum : uint8_t {
  NUMBER_START,     // nothing yet
  NUMBER_MINUS,     // "-"
  NUMBER_INTEGER,   // "-12"                 (complete)
  NUMBER_ZERO,      // "-0": no digit may follow (complete)
  NUMBER_FRACTION,  // "1.5"                 (complete)
  NUMBER_POINT,     // "1."
  NUMBER_E,         // "1e"
  NUMBER_E_SIGN,    // "1e-"
  NUMBER_EXPONENT   // "1e-5"                (complete)
};
// Ordered so that the states a character may follow are ranges: '.' follows INTEGER
// and ZERO, 'e' those and FRACTION; a fraction digit follows FRACTION and POINT, an
// exponent digit E and later.
#define NUMBER_IN(state, first, last) ((uint8_t)((state) - NUMBER_##first) <= NUMBER_##last - NUMBER_##first)

OUT_OF_LINE static bool parse_number(const char *text, uint8_t length, float *value,
                                                   int32_t *integer) {
  uint32_t digits = 0;
  int8_t exponent = 0;  // of the digits kept: fraction digits less dropped integer digits
  uint8_t written = 0;  // the exponent as written (saturated)
  uint8_t state = NUMBER_START;
  bool negative = false, exponent_negative = false;
  for (; length != 0; length--) {
    char c = *text++;
    uint8_t digit = (uint8_t)(c - '0');
    if (digit < 10u) {
      if (state >= NUMBER_E) {
        written = written < 20u ? (uint8_t)(written * 10u + digit) : 200u;  // 200: out of every range
        state = NUMBER_EXPONENT;
      } else if (state == NUMBER_ZERO) {
        return false;
      } else {
        bool fraction = state >= NUMBER_FRACTION;
        if (digits <= 214748364u) {
          digits = digits * 10u + digit;
          exponent = (int8_t)(exponent - fraction);
        } else {
          exponent = (int8_t)(exponent + !fraction);
        }
        state = fraction ? NUMBER_FRACTION : state == NUMBER_INTEGER || digit != 0 ? NUMBER_INTEGER : NUMBER_ZERO;
      }
    } else if (c == '-' && (state == NUMBER_START || state == NUMBER_E)) {
      if (state == NUMBER_START) negative = true; else exponent_negative = true;
      state++;
    } else if (c == '+' && state == NUMBER_E) {
      state = NUMBER_E_SIGN;
    } else if (c == '.' && NUMBER_IN(state, INTEGER, ZERO)) {
      state = NUMBER_POINT;
    } else if ((c | 0x20) == 'e' && NUMBER_IN(state, INTEGER, FRACTION)) {
      state = NUMBER_E;
    } else {
      return false;
    }
  }
  if (!NUMBER_IN(state, INTEGER, FRACTION) && state != NUMBER_EXPONENT) return false;
  *integer = !negative && state <= NUMBER_ZERO && exponent == 0 && digits <= (uint32_t)PROTO_ID_MAX
                 ? (int32_t)digits
                 : -1;
  int16_t scale_by = exponent_negative ? exponent - written : exponent + written;
  float number = (float)digits;
  if (digits != 0) {
    int16_t magnitude = scale_by < 0 ? -scale_by : scale_by;
    uint8_t n = magnitude > 45 ? 45 : (uint8_t)magnitude;  // 1e45 is infinite already
    float scale = 1.0f;
    for (; n != 0; n--) scale *= 10.0f;
    number = scale_by < 0 ? number / scale : number * scale;
  }
  *value = negative ? -number : number;
  return true;
}

// A primitive as JSON spells it: a number or a literal.
static bool primitive_is_json(const char *text, uint8_t length) {
  float number;
  int32_t integer;
  return word_index(text, length, proto_literals) < 3 || parse_number(text, length, &number, &integer);
}

// ---- syntax ----
//
// Each check is made in one place. jsmn checks what it sees anyway: that brackets match
// and every container is closed, the escapes, at most PROTO_MAX_TOKENS tokens. It leaves
// to its caller much of what JSON says between and inside the tokens: separators
// (`{"x" 1}`, `[1,]`, `{"z"::3}`), a primitive's spelling (`tru`, `1.2.3`), a key having
// exactly one value, blanks other than space and tab, a primitive or a container as a
// key. That is checked here first, character by character, on every level (a nested
// value that is not JSON is refused as well, though only the top-level keys are used);
// read_request() checks that the object is the whole line. So jsmn runs without
// JSMN_STRICT: all its strict mode would refuse is refused here already.

// What may come next, as bits.
#define ALLOW_VALUE 0x01
#define ALLOW_KEY 0x02
#define ALLOW_COLON 0x04
#define ALLOW_COMMA 0x08
#define ALLOW_END 0x10  // of the innermost container

// A line of n tokens nests at most n - 1 containers deep: a line that nests deeper than
// the 31 containers line_is_json() keeps track of is refused by jsmn.
static_assert(PROTO_MAX_TOKENS <= 32, "line_is_json() keeps at most 31 open containers");

static bool line_is_json(const char *text, const char *end) {
  // The open containers, one bit each above a leading 1, innermost lowest: 1 = object.
  uint32_t open = 1;
  uint8_t allow = ALLOW_VALUE;
  for (; text < end; text++) {
    char c = *text;
    bool in_object = (uint8_t)open & 1u;
    if (is_blank(c)) continue;
    if (c == ':') {
      if (!(allow & ALLOW_COLON)) return false;
      allow = ALLOW_VALUE;
      continue;
    }
    if (c == ',') {
      if (!(allow & ALLOW_COMMA)) return false;
      allow = in_object ? ALLOW_KEY : ALLOW_VALUE;
      continue;
    }
    if (c == '}' || c == ']') {  // which of the two: jsmn checks that
      if (!(allow & ALLOW_END)) return false;
      open >>= 1;
    } else if (c == '"') {
      do {
        if (*text == '\\') text++;
        if (++text >= end) return false;
      } while (*text != '"');
      if (allow & ALLOW_KEY) {
        allow = ALLOW_COLON;
        continue;
      }
      if (!(allow & ALLOW_VALUE)) return false;
    } else if (!(allow & ALLOW_VALUE)) {
      return false;
    } else if (c == '{' || c == '[') {
      open <<= 1;
      allow = ALLOW_VALUE | ALLOW_END;
      if (c == '{') {
        open |= 1u;
        allow = ALLOW_KEY | ALLOW_END;
      }
      continue;
    } else {
      const char *primitive = text;
      while (text < end && *text > ' ' && *text != ',' && *text != ']' && *text != '}') text++;
      if (!primitive_is_json(primitive, (uint8_t)(text - primitive))) return false;
      text--;
    }
    allow = ALLOW_COMMA | ALLOW_END;  // a value is complete
  }
  return true;
}

// ---- tokens ----

#ifndef JSMN_PARENT_LINKS
#error "the token walk finds the top-level keys by jsmn's parent links: build with -DJSMN_PARENT_LINKS"
#endif

// Inlined into read_request(), which has the token array by pointer, not in its frame.
static int tokenize(const char *line, uint8_t end, jsmntok_t *tokens) {
  if (tokens == NULL) __builtin_unreachable();  // lets jsmn's counting mode go
  jsmn_parser parser;
  jsmn_init(&parser);
  return jsmn_parse(&parser, line, end, tokens, PROTO_MAX_TOKENS);
}

static proto_slice token_slice(const jsmntok_t *token) {
  proto_slice slice = {(uint8_t)token->start, (uint8_t)(token->end - token->start)};
  return slice;
}

// The index of a token's text in a word list (see word_index()), 0xFF when the token is
// not of `type`.
OUT_OF_LINE static uint8_t token_word(const char *line, const jsmntok_t *token, jsmntype_t type,
                                                    const char *words) {
  if (token->type != type) return 0xFF;
  return word_index(line + token->start, (uint8_t)(token->end - token->start), words);
}

// A number value; `integer` as parse_number() gives it.
OUT_OF_LINE static bool token_number(const char *line, const jsmntok_t *token, float *number,
                                                   int32_t *integer) {
  return token->type == JSMN_PRIMITIVE &&
         parse_number(line + token->start, (uint8_t)(token->end - token->start), number, integer);
}

// A value of a numeric kind, within the kind's range (NaN and infinities never are).
OUT_OF_LINE static bool in_range(float value, uint8_t kind) {
  const float *range = kind_ranges[kind];
  return value >= flash_float(&range[0]) && value <= flash_float(&range[1]);
}

// A number token of a numeric kind into `field`, within the kind's range: a float for
// the kinds up to SETTING, a uint8_t for the whole-number kinds (a whole number, no fraction
// or exponent); false when it is not.
OUT_OF_LINE static bool read_number(const char *line, const jsmntok_t *token, uint8_t kind, char *field) {
  float number;
  int32_t integer;  // -1 for any number but a whole one, see parse_number()
  if (!token_number(line, token, &number, &integer) || !in_range(number, kind)) return false;
  if (kind <= PROTO_KIND_SETTING) {
    memcpy(field, &number, sizeof(number));
  } else {
    if (integer < 0) return false;
    *field = (char)integer;
  }
  return true;
}

// One key's value into its field of the request; false when it is not of the key's kind.
OUT_OF_LINE static bool read_value(const char *line, const jsmntok_t *value, proto_key which, proto_request *request) {
  const uint8_t kind = flash_byte(&key_places[which].kind);
  char *field = (char *)request + flash_byte(&key_places[which].offset);
  if (kind == PROTO_KIND_JOINT && value->type == JSMN_STRING) {
    uint8_t joint = token_word(line, value, JSMN_STRING, settings_servo_names);
    if (!in_range(joint, PROTO_KIND_JOINT)) return false;  // the count of words when not one
    *field = (char)joint;
  } else if (kind <= PROTO_KIND_JOINT) {
    return read_number(line, value, kind, field);
  } else if (kind == PROTO_KIND_BOOL) {
    uint8_t literal = token_word(line, value, JSMN_PRIMITIVE, proto_literals);
    if (literal > 1) return false;
    *field = literal == 0;
  } else if (kind == PROTO_KIND_WORD) {
    if (value->type != JSMN_STRING) return false;
    proto_slice slice = token_slice(value);
    memcpy(field, &slice, sizeof(slice));
  } else {  // POINT: [x, y], each a number in MM
    if (value->type != JSMN_ARRAY || value->size != 2) return false;
    for (uint8_t i = 0; i < 2; i++) {
      if (!read_number(line, value + 1 + i, PROTO_KIND_MM, field + i * sizeof(float))) return false;
    }
  }
  return true;
}

// The walk over the tokens of a line that is JSON (line_is_json()); out of line, with
// the token array in its caller's frame, so that its own locals stay within reach of
// the AVR's short frame-pointer offsets.
//
// The top-level keys are the tokens whose parent is the object; a value follows its
// key. Two passes over them: first the id, so that every later error can still be
// echoed with it, and the command, which decides what the other keys may be; then the
// other keys.
OUT_OF_LINE static proto_status read_request(const char *line, uint8_t end, jsmntok_t *tokens,
                                                           proto_request *request) {
  // Token offsets count from the line's first byte, as the request's slices do.
  int count = tokenize(line, end, tokens);
  // tokens[0] is the object line_is_json() began with: nothing may follow it.
  if (count <= 0 || tokens[0].end != end) return PROTO_BAD_JSON;
  const jsmntok_t *last = tokens + count;
  proto_status status = PROTO_OK;
  for (uint8_t pass = 0; pass < 2; pass++) {
    for (jsmntok_t *key = tokens + 1; key < last; key++) {
      if (key->parent != 0) continue;  // a value, or inside one
      const jsmntok_t *value = key + 1;
      if (pass == 0) {
        uint8_t which = token_word(line, key, JSMN_STRING, key_words);
        key->size = which;  // a key's size, always 1, now holds its key
        // A top-level key given twice is bad_json. The pass goes on, so that an id after
        // it is still read for the reply, unless the key is the id: then no id is readable.
        // Keys are compared with their closing quotes: equal keys have equal lengths.
        for (const jsmntok_t *other = tokens + 1; other < key; other++) {
          if (other->parent == 0 &&
              memcmp(line + other->start, line + key->start, (size_t)(key->end - key->start + 1)) == 0) {
            if (which == PROTO_KEY_ID) {
              request->has_id = 0;
              return PROTO_BAD_JSON;
            }
            status = PROTO_BAD_JSON;  // no other key sets it: it stays, and goes first
          }
        }
        if (status == PROTO_BAD_JSON && which != PROTO_KEY_ID) continue;  // only the id matters now
        if (which == PROTO_KEY_ID) {
          float number;
          request->has_id = token_number(line, value, &number, &request->id) && request->id >= 0;
          if (!request->has_id && status == PROTO_OK) {  // a bad command goes first
            status = PROTO_BAD_VALUE;
            request->error_key = token_slice(key);
          }
        } else if (which == PROTO_KEY_CMD) {
          uint8_t command = token_word(line, value, JSMN_STRING, command_words);
          if (command == 0xFF) {
            status = PROTO_BAD_VALUE;
            request->error_key = token_slice(key);
          } else if (command >= PROTO_COMMAND_COUNT) {
            status = PROTO_UNKNOWN_COMMAND;
          } else {
            request->command = (proto_command)command;
          }
        }
        continue;
      }
      uint8_t which = (uint8_t)key->size;
      if (which == PROTO_KEY_CMD || which == PROTO_KEY_ID) continue;  // read in the first pass
      request->error_key = token_slice(key);  // whatever goes wrong now is this key's
      if (request->command == PROTO_CMD_SET) {
        if (request->setting_count >= PROTO_MAX_SETTINGS) return PROTO_BAD_VALUE;
        proto_setting *setting = &request->settings[request->setting_count++];
        if (!read_number(line, value, PROTO_KIND_SETTING, (char *)&setting->value)) return PROTO_BAD_VALUE;
        setting->name = request->error_key;
        continue;
      }
      // An unknown key (a string, as line_is_json() has every key: PROTO_KEY_NONE) has no bit
      // in any command's keys either.
      const proto_keys bit = (proto_keys)1 << which;
      if (!(proto_command_keys(request->command) & bit)) return PROTO_UNKNOWN_KEY;
      request->has |= bit;
      if (!read_value(line, value, (proto_key)which, request)) return PROTO_BAD_VALUE;
    }
    if (status != PROTO_OK) return status;
  }
  request->error_key.length = 0;
  proto_keys missing = flash_word32(&command_key_table[request->command].required) & ~request->has;
  if (missing) {
    uint8_t which = 0;
    for (; !(missing & 1u); missing >>= 1) which++;
    request->error_missing = (proto_key)which;
    return PROTO_MISSING_VALUE;
  }
  if (request->command == PROTO_CMD_SET && request->setting_count == 0) return PROTO_MISSING_VALUE;
  return PROTO_OK;
}

// Out of line so that its token array is gone from the stack before a command runs.
OUT_OF_LINE proto_status proto_parse(char *line, uint8_t length, proto_request *request) {
  memset(request, 0, sizeof(*request));
  request->error_missing = PROTO_KEY_NONE;
  // Brackets framing: <...> is {...}. Leading and trailing blanks are ignored.
  char *first = line, *end = line + length;
  while (first < end && is_blank(*first)) first++;
  while (end > first && is_blank(end[-1])) end--;
  if (first == end) return PROTO_BAD_JSON;
  // A human at a terminal: a bare help (or ?) is the help command.
  if (word_index(first, (uint8_t)(end - first), FLASH_STR("help\0?\0")) < 2) {
    request->command = PROTO_CMD_HELP;
    return PROTO_OK;
  }
  if (*first == '<' && end[-1] == '>') {
    *first = '{';
    end[-1] = '}';
  }
  if (*first != '{' || !line_is_json(first, end)) return PROTO_BAD_JSON;
  jsmntok_t tokens[PROTO_MAX_TOKENS];
  return read_request(line, (uint8_t)(end - line), tokens, request);
}
