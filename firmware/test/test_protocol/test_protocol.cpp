#include <gtest/gtest.h>

#include <cmath>
#include <random>
#include <string>
#include <vector>

#include "framer_push.h"
#include "protocol.h"

namespace {

// Parses a copy of `text` as one line.
proto_status parse(const std::string &text, proto_request *request, std::string *line = nullptr) {
  static char buffer[PROTO_LINE_MAX + 1];
  EXPECT_LE(text.size(), (size_t)PROTO_LINE_MAX);
  memcpy(buffer, text.data(), text.size());
  buffer[text.size()] = '\0';
  proto_status status = proto_parse(buffer, (uint8_t)text.size(), request);
  if (line) *line = std::string(buffer, text.size());
  return status;
}

proto_status parse(const std::string &text) {
  proto_request request;
  return parse(text, &request);
}

std::string slice(const std::string &line, proto_slice s) { return line.substr(s.start, s.length); }

}  // namespace

TEST(Framer, EndsALineAtLfCrOrCrlf) {
  proto_framer framer;
  proto_framer_init(&framer);
  std::vector<pushed> lines = push_bytes(&framer, "{\"a\":1}\n{\"b\":2}\r{\"c\":3}\r\n{\"d\":4}\n");
  ASSERT_EQ(events_of(lines), std::vector<proto_line_event>(4, PROTO_LINE_READY));
  EXPECT_EQ(lines[0].line, "{\"a\":1}");
  EXPECT_EQ(lines[1].line, "{\"b\":2}");
  EXPECT_EQ(lines[2].line, "{\"c\":3}");
  EXPECT_EQ(lines[3].line, "{\"d\":4}");
}

TEST(Framer, CrlfIsOneEndingEvenSplitAcrossReads) {
  proto_framer framer;
  proto_framer_init(&framer);
  EXPECT_EQ(push_all(&framer, "ab\r"), std::vector<proto_line_event>{PROTO_LINE_READY});
  EXPECT_STREQ(framer.line, "ab");
  // The LF comes later, in a read of its own: it ends nothing.
  EXPECT_EQ(push_all(&framer, "\n"), std::vector<proto_line_event>{});
  EXPECT_EQ(push_all(&framer, "cd\r\n"), std::vector<proto_line_event>{PROTO_LINE_READY});
  EXPECT_STREQ(framer.line, "cd");
}

TEST(Framer, EmptyLinesAreLinesButCrlfIsNotTwo) {
  proto_framer framer;
  proto_framer_init(&framer);
  // LF LF: two endings; CR CR: two; CRLF CRLF: two; LF CR: two.
  EXPECT_EQ(push_all(&framer, "\n\n").size(), 2u);
  EXPECT_EQ(push_all(&framer, "\r\r").size(), 2u);
  EXPECT_EQ(push_all(&framer, "\r\n\r\n").size(), 2u);
  EXPECT_EQ(push_all(&framer, "\n\r").size(), 2u);
  EXPECT_EQ(framer.length, 0);
}

TEST(Framer, ACarriageReturnInsideALineEndsIt) {
  proto_framer framer;
  proto_framer_init(&framer);
  std::vector<pushed> lines = push_bytes(&framer, "{\"x\":1,\r\"y\":2}\r");
  ASSERT_EQ(events_of(lines), (std::vector<proto_line_event>{PROTO_LINE_READY, PROTO_LINE_READY}));
  EXPECT_EQ(lines[0].line, "{\"x\":1,");
  EXPECT_EQ(lines[1].line, "\"y\":2}");
}

TEST(Framer, OverlongLineIsReportedOnceAtItsEnding) {
  for (const char *ending : {"\n", "\r", "\r\n"}) {
    proto_framer framer;
    proto_framer_init(&framer);
    std::string longline(PROTO_LINE_MAX + 50, 'a');
    EXPECT_EQ(push_all(&framer, longline), std::vector<proto_line_event>{});
    EXPECT_EQ(push_all(&framer, ending + std::string("{}") + ending),
              (std::vector<proto_line_event>{PROTO_LINE_OVERFLOW, PROTO_LINE_READY}))
        << ending;
    EXPECT_STREQ(framer.line, "{}");
  }
}

TEST(Framer, LineOfExactlyTheMaximumIsAccepted) {
  proto_framer framer;
  proto_framer_init(&framer);
  std::string line(PROTO_LINE_MAX, 'b');
  EXPECT_EQ(push_all(&framer, line + "\n"), std::vector<proto_line_event>{PROTO_LINE_READY});
  EXPECT_EQ(framer.length, PROTO_LINE_MAX);
  EXPECT_EQ(push_all(&framer, line + "b\n"), std::vector<proto_line_event>{PROTO_LINE_OVERFLOW});
}

TEST(Framer, OverlongLineWithNulIsTooLong) {
  proto_framer framer;
  proto_framer_init(&framer);
  std::string bytes(PROTO_LINE_MAX + 3, 'c');
  bytes[PROTO_LINE_MAX + 1] = '\0';  // past the limit: the line is too long, not binary
  EXPECT_EQ(push_all(&framer, bytes + "\n{}\n"),
            (std::vector<proto_line_event>{PROTO_LINE_OVERFLOW, PROTO_LINE_READY}));
}

TEST(Framer, NulByteMarksTheLineBinary) {
  proto_framer framer;
  proto_framer_init(&framer);
  std::string bytes("{\"x\":1", 6);
  bytes.push_back('\0');
  bytes += ",\"y\":2}\n";
  EXPECT_EQ(push_all(&framer, bytes), std::vector<proto_line_event>{PROTO_LINE_BINARY});
  EXPECT_EQ(push_all(&framer, "{}\n"), std::vector<proto_line_event>{PROTO_LINE_READY});
}

TEST(Parse, MoveWithAllOptionalFields) {
  proto_request r;
  ASSERT_EQ(parse("{\"x\":120,\"y\":-80.5,\"z\":30,\"pitch\":45,\"speed\":60,\"id\":7}", &r), PROTO_OK);
  EXPECT_EQ(r.command, PROTO_CMD_MOVE);
  EXPECT_FLOAT_EQ(r.x, 120.0f);
  EXPECT_FLOAT_EQ(r.y, -80.5f);
  EXPECT_FLOAT_EQ(r.z, 30.0f);
  EXPECT_FLOAT_EQ(r.pitch, 45.0f);
  EXPECT_FLOAT_EQ(r.speed, 60.0f);
  EXPECT_EQ(r.has, PROTO_BIT(X) | PROTO_BIT(Y) | PROTO_BIT(Z) | PROTO_BIT(PITCH) | PROTO_BIT(SPEED));
  EXPECT_TRUE(r.has_id);
  EXPECT_EQ(r.id, 7);
}

TEST(Parse, AngleBracketFramingEqualsBraces) {
  proto_request braces, brackets;
  ASSERT_EQ(parse("{\"x\":120,\"y\":80}", &braces), PROTO_OK);
  ASSERT_EQ(parse("<\"x\":120,\"y\":80>", &brackets), PROTO_OK);
  EXPECT_EQ(brackets.command, PROTO_CMD_MOVE);
  EXPECT_FLOAT_EQ(brackets.x, braces.x);
  EXPECT_FLOAT_EQ(brackets.y, braces.y);
  ASSERT_EQ(parse("  <\"cmd\":\"status\">  ", &brackets), PROTO_OK);
  EXPECT_EQ(brackets.command, PROTO_CMD_STATUS);
  EXPECT_EQ(parse("<\"x\":1,\"y\":2}"), PROTO_BAD_JSON);
  EXPECT_EQ(parse("{\"x\":1,\"y\":2>"), PROTO_BAD_JSON);
  EXPECT_EQ(parse("<"), PROTO_BAD_JSON);
  EXPECT_EQ(parse("<<\"x\":1>>"), PROTO_BAD_JSON);
}

TEST(Parse, NumbersFollowTheJsonGrammar) {
  proto_request r;
  ASSERT_EQ(parse("{\"x\":1.5e2,\"y\":-2E-1}", &r), PROTO_OK);
  EXPECT_FLOAT_EQ(r.x, 150.0f);
  EXPECT_FLOAT_EQ(r.y, -0.2f);
  ASSERT_EQ(parse("{\"x\":0,\"y\":-0.25}", &r), PROTO_OK);
  EXPECT_FLOAT_EQ(r.y, -0.25f);
  ASSERT_EQ(parse("{\"x\":0.05,\"y\":4999.999999999}", &r), PROTO_OK);
  EXPECT_FLOAT_EQ(r.x, 0.05f);
  EXPECT_FLOAT_EQ(r.y, 5000.0f);
  ASSERT_EQ(parse("{\"x\":12.5e-1,\"y\":0.000000000000000001e18}", &r), PROTO_OK);
  EXPECT_FLOAT_EQ(r.x, 1.25f);
  EXPECT_FLOAT_EQ(r.y, 1.0f);
  ASSERT_EQ(parse("{\"x\":-0,\"y\":1,\"id\":1000000000}", &r), PROTO_OK);
  EXPECT_EQ(r.id, 1000000000);
  for (const char *bad : {"01", "1.", ".5", "-", "1e", "1e+", "+1", "1.2.3", "--1", "0x10", "1ee2"}) {
    EXPECT_EQ(parse(std::string("{\"x\":") + bad + ",\"y\":1}"), PROTO_BAD_JSON) << bad;
  }
}

TEST(Parse, EveryCommandWord) {
  struct {
    const char *line;
    proto_command command;
  } cases[] = {
      {"{\"cmd\":\"pick\",\"x\":1,\"y\":2,\"z\":3,\"id\":4}", PROTO_CMD_PICK},
      {"{\"cmd\":\"grip\",\"open\":true}", PROTO_CMD_GRIP},
      {"{\"cmd\":\"home\"}", PROTO_CMD_HOME},
      {"{\"cmd\":\"stop\"}", PROTO_CMD_STOP},
      {"{\"cmd\":\"status\"}", PROTO_CMD_STATUS},
      {"{\"cmd\":\"get\"}", PROTO_CMD_GET},
      {"{\"cmd\":\"get\",\"key\":\"L1\"}", PROTO_CMD_GET},
      {"{\"cmd\":\"set\",\"L1\":100}", PROTO_CMD_SET},
      {"{\"cmd\":\"save\"}", PROTO_CMD_SAVE},
      {"{\"cmd\":\"defaults\"}", PROTO_CMD_DEFAULTS},
  };
  for (const auto &c : cases) {
    proto_request r;
    EXPECT_EQ(parse(c.line, &r), PROTO_OK) << c.line;
    EXPECT_EQ(r.command, c.command) << c.line;
  }
}

TEST(Parse, GripOpenAndGetKey) {
  proto_request r;
  std::string line;
  ASSERT_EQ(parse("{\"cmd\":\"grip\",\"open\":false}", &r), PROTO_OK);
  EXPECT_EQ(r.open, 0);
  ASSERT_EQ(parse("{\"cmd\":\"grip\",\"open\":true}", &r), PROTO_OK);
  EXPECT_EQ(r.open, 1);
  ASSERT_EQ(parse(" {\"cmd\":\"get\",\"key\":\"arm_yaw\"}", &r, &line), PROTO_OK);
  EXPECT_TRUE(proto_has(&r, PROTO_KEY_KEY));
  EXPECT_EQ(slice(line, r.key), "arm_yaw");
}

TEST(Parse, SetCollectsNamesAndValues) {
  proto_request r;
  std::string line;
  ASSERT_EQ(parse("<\"cmd\":\"set\",\"L1\":105,\"arm_x\":-40.5,\"id\":3>", &r, &line), PROTO_OK);
  ASSERT_EQ(r.setting_count, 2);
  EXPECT_EQ(slice(line, r.settings[0].name), "L1");
  EXPECT_FLOAT_EQ(r.settings[0].value, 105.0f);
  EXPECT_EQ(slice(line, r.settings[1].name), "arm_x");
  EXPECT_FLOAT_EQ(r.settings[1].value, -40.5f);
  EXPECT_EQ(r.id, 3);
}

TEST(Parse, BadJson) {
  for (const char *line : {"", "   ", "[1,2]", "\"x\"", "42", "{", "}", "{\"x\":1,}", "{\"x\" 1}",
                           "{\"x\":1}{\"y\":2}", "{\"x\":1} 7", "{x:1}", "{\"x\":tru,\"y\":1}",
                           "{\"x\":NaN,\"y\":1}", "{\"x\":Infinity,\"y\":1}", "{\"x\":1,\"x\":2,\"y\":1}",
                           "{\"a\\q\":1}", "{1:2}", "{\"x\"}", "garbage", "{\"x\":1,\"y\":2"}) {
    EXPECT_EQ(parse(line), PROTO_BAD_JSON) << line;
  }
}

// Nested values are checked as JSON too, though only top-level keys are used.
TEST(Parse, NestedValuesMustBeWellFormed) {
  for (const char *line : {"{\"x\":1,\"y\":2,\"w\":[1 2]}", "{\"x\":1,\"y\":2,\"z\"::3}",
                           "{\"x\":1,\"y\":2,\"w\":[1,{\"a\":nul}]}", "{\"x\":[1,],\"y\":2}",
                           "{\"x\":[1}],\"y\":2}", "{\"x\":{\"a\"},\"y\":2}", "{\"x\":{1:2},\"y\":2}",
                           "{\"x\":1,\"y\":2,\"w\":[[[1]]}", "{\"a\\u00g9\":1}", "{\"a\\u00e\":1}"}) {
    EXPECT_EQ(parse(line), PROTO_BAD_JSON) << line;
  }
  EXPECT_EQ(parse("{\"x\":1,\"y\":2,\"w\":[[[{\"a\":[]}]],{},\"s\",true]}"), PROTO_UNKNOWN_KEY);
  EXPECT_EQ(parse("{\"x\":[ 1 , 2 ],\"y\":2}"), PROTO_BAD_VALUE);
  EXPECT_EQ(parse("{\"a\\u00e9\\n\":1}"), PROTO_UNKNOWN_KEY);
}

// What a tokenizer may let through between and inside tokens is still refused: keys with
// more or fewer than one value, values with a value, stray or missing separators, carriage
// returns and line feeds as blanks.
TEST(Parse, SeparatorsAndValuesPerKeyAreChecked) {
  for (const char *line : {"{\"x\":1 \"y\":2}", "{\"x\":1,,\"y\":2}", "{,\"x\":1,\"y\":2}",
                           "{\"x\":1,\"y\":2,}", "{\"x\":\"a\":\"b\",\"y\":2}", "{\"x\":1:2,\"y\":2}",
                           "{\"x\":1,\"y\":2,\"w\":[\"a\":1]}", "{\"x\":1,\"y\":2,\"w\":[1:2]}",
                           "{\"x\":1,\"y\":2,\"w\":[,1]}", "{\"x\":1,\"y\":2,\"w\":{\"a\":1,}}",
                           "{\"x\":1,\"y\":2,\"w\":[1]:3}", "{\"x\":1,\"y\":2,\"w\":[1][2]}",
                           "{\"x\":1,\r\"y\":2}", "{\"x\":1,\"y\":2\n}", "{\"x\":1,\"y\":2,\"w\"}",
                           "{\"x\":1,\"y\":2,\"w\":}", "{\"x\":1,\"y\":2,\"w\":[1,2}]"}) {
    EXPECT_EQ(parse(line), PROTO_BAD_JSON) << line;
  }
  // Only top-level keys must be unique: nested objects are never read.
  EXPECT_EQ(parse("{\"x\":1,\"y\":2,\"w\":{\"a\":1,\"a\":2}}"), PROTO_UNKNOWN_KEY);
  EXPECT_EQ(parse("{ \"x\" :\t1 , \"y\" : [ ] }"), PROTO_BAD_VALUE);
}

// A line may hold PROTO_MAX_TOKENS tokens (each key, value, object and array is one).
TEST(Parse, TokenLimit) {
  std::string within = "{\"x\":1,\"y\":2,\"w\":[";
  for (int i = 0; i < PROTO_MAX_TOKENS - 7; i++) within += i ? ",0" : "0";
  EXPECT_EQ(parse(within + "]}"), PROTO_UNKNOWN_KEY);      // 30 tokens
  EXPECT_EQ(parse(within + ",0]}"), PROTO_BAD_JSON);       // 31
}

// Nesting as deep as the token limit allows is still JSON.
TEST(Parse, DeepNestingWithinTheTokenLimit) {
  std::string line = "{\"x\":1,\"y\":2,\"w\":" + std::string(23, '[') + "1" + std::string(23, ']') + "}";
  EXPECT_EQ(parse(line), PROTO_UNKNOWN_KEY);  // 30 tokens
  line = "{\"x\":1,\"y\":2,\"w\":" + std::string(24, '[') + "1" + std::string(24, ']') + "}";
  EXPECT_EQ(parse(line), PROTO_BAD_JSON);  // 31
  EXPECT_EQ(parse("{\"x\":1,\"y\":2,\"w\":[[1]]]}"), PROTO_BAD_JSON);
  // Deeper than the syntax walk keeps track of (31 containers): refused all the same.
  EXPECT_EQ(parse("{\"w\":" + std::string(40, '[') + std::string(40, ']') + "}"), PROTO_BAD_JSON);
  EXPECT_EQ(parse("{\"w\":" + std::string(40, '[') + std::string(39, ']') + "}}"), PROTO_BAD_JSON);
  EXPECT_EQ(parse("{\"x\":1,\"y\":2,\"w\":[[1]}"), PROTO_BAD_JSON);
}

// Empty strings are values and keys like any other; keys that are prefixes of one
// another are different keys; a key given twice is broken JSON (its id: see
// DuplicateKeyKeepsAReadableId).
TEST(Parse, EmptyStringsAndKeysThatArePrefixes) {
  proto_request r;
  std::string line;
  ASSERT_EQ(parse("{\"cmd\":\"get\",\"key\":\"\"}", &r, &line), PROTO_OK);
  EXPECT_TRUE(proto_has(&r, PROTO_KEY_KEY));
  EXPECT_EQ(r.key.length, 0);
  EXPECT_EQ(parse("{\"\":\"\",\"x\":1,\"y\":2}"), PROTO_UNKNOWN_KEY);
  EXPECT_EQ(parse("{\"x\":1,\"y\":2,\"xy\":3}"), PROTO_UNKNOWN_KEY);
  ASSERT_EQ(parse("{\"cmd\":\"set\",\"arm_x\":1,\"arm_xx\":2,\"arm\":3}", &r, &line), PROTO_OK);
  ASSERT_EQ(r.setting_count, 3);
  EXPECT_EQ(slice(line, r.settings[1].name), "arm_xx");
  EXPECT_EQ(parse("{\"cmd\":\"set\",\"L1\":1,\"L1\":2}"), PROTO_BAD_JSON);
  EXPECT_EQ(parse("{\"id\":5,\"x\":1,\"y\":2,\"x\":3}", &r), PROTO_BAD_JSON);
}

// The id is echoed whenever it is readable: a key given twice spoils the line, not the
// id, unless that key is the id itself.
TEST(Parse, DuplicateKeyKeepsAReadableId) {
  proto_request r;
  for (const char *line : {"{\"id\":5,\"x\":1,\"x\":2}", "{\"x\":1,\"x\":2,\"id\":5}", "{\"x\":1,\"id\":5,\"x\":2}",
                           "{\"cmd\":\"status\",\"cmd\":\"stop\",\"id\":5}", "{\"cmd\":\"nope\",\"x\":1,\"x\":2,\"id\":5}",
                           "{\"cmd\":\"set\",\"L1\":1,\"L1\":2,\"id\":5}", "{\"y\":\"bad\",\"y\":2,\"w\":0,\"id\":5}"}) {
    EXPECT_EQ(parse(line, &r), PROTO_BAD_JSON) << line;
    EXPECT_TRUE(r.has_id) << line;
    EXPECT_EQ(r.id, 5) << line;
  }
  EXPECT_EQ(parse("{\"x\":1,\"x\":2,\"id\":-1}", &r), PROTO_BAD_JSON);  // broken JSON goes first
  EXPECT_FALSE(r.has_id);
}

TEST(Parse, DuplicatedIdIsNotReadable) {
  proto_request r;
  for (const char *line : {"{\"id\":5,\"id\":5}", "{\"id\":5,\"x\":1,\"y\":2,\"id\":6}", "{\"x\":1,\"id\":5,\"id\":5}",
                           "{\"x\":1,\"x\":2,\"id\":5,\"id\":5}", "{\"id\":\"a\",\"id\":5}"}) {
    EXPECT_EQ(parse(line, &r), PROTO_BAD_JSON) << line;
    EXPECT_FALSE(r.has_id) << line;
  }
}

// Exponents far out of range give zero or infinity, never a wrapped-around value.
TEST(Parse, ExtremeExponents) {
  proto_request r;
  ASSERT_EQ(parse("{\"x\":0e999,\"y\":1e-999}", &r), PROTO_OK);
  EXPECT_EQ(r.x, 0.0f);
  EXPECT_EQ(r.y, 0.0f);
  ASSERT_EQ(parse("{\"x\":-0.0,\"y\":1E+2,\"z\":123456789012345678901234567890e-27}", &r), PROTO_OK);
  EXPECT_FLOAT_EQ(r.y, 100.0f);
  EXPECT_FLOAT_EQ(r.z, 123.456789f);
  EXPECT_EQ(parse("{\"cmd\":\"set\",\"L1\":4e2000}"), PROTO_BAD_VALUE);
  ASSERT_EQ(parse("{\"cmd\":\"set\",\"L1\":4e0000000000000000000000000000000000000000000000000000000000000000000009}", &r),
            PROTO_OK);  // leading zeros of an exponent count for nothing
  EXPECT_FLOAT_EQ(r.settings[0].value, 4e9f);
  EXPECT_EQ(parse("{\"x\":1,\"y\":2,\"id\":7e0}"), PROTO_BAD_VALUE);
  EXPECT_EQ(parse("{\"x\":1,\"y\":2,\"id\":02}"), PROTO_BAD_JSON);
}

TEST(Parse, UnknownCommandAndKey) {
  EXPECT_EQ(parse("{\"cmd\":\"dance\"}"), PROTO_UNKNOWN_COMMAND);
  EXPECT_EQ(parse("{\"cmd\":\"\"}"), PROTO_UNKNOWN_COMMAND);
  EXPECT_EQ(parse("{\"cmd\":\"STATUS\"}"), PROTO_UNKNOWN_COMMAND);
  EXPECT_EQ(parse("{\"x\":1,\"y\":2,\"w\":3}"), PROTO_UNKNOWN_KEY);
  EXPECT_EQ(parse("{\"cmd\":\"home\",\"x\":1}"), PROTO_UNKNOWN_KEY);
  EXPECT_EQ(parse("{\"cmd\":\"pick\",\"x\":1,\"y\":2,\"pitch\":3}"), PROTO_UNKNOWN_KEY);
  EXPECT_EQ(parse("{\"cmd\":\"status\",\"key\":\"L1\"}"), PROTO_UNKNOWN_KEY);
  EXPECT_EQ(parse("{\"foo\":1}"), PROTO_UNKNOWN_KEY);
}

TEST(Parse, MissingValue) {
  EXPECT_EQ(parse("{}"), PROTO_MISSING_VALUE);
  EXPECT_EQ(parse("{\"y\":1}"), PROTO_MISSING_VALUE);
  EXPECT_EQ(parse("{\"x\":1}"), PROTO_MISSING_VALUE);
  EXPECT_EQ(parse("{\"x\":1,\"z\":1}"), PROTO_MISSING_VALUE);
  EXPECT_EQ(parse("{\"cmd\":\"pick\",\"x\":1}"), PROTO_MISSING_VALUE);
  EXPECT_EQ(parse("{\"cmd\":\"grip\"}"), PROTO_MISSING_VALUE);
  EXPECT_EQ(parse("{\"cmd\":\"set\"}"), PROTO_MISSING_VALUE);
  EXPECT_EQ(parse("{\"cmd\":\"set\",\"id\":1}"), PROTO_MISSING_VALUE);
}

TEST(Parse, BadValue) {
  for (const char *line : {
           "{\"x\":\"1\",\"y\":2}", "{\"x\":true,\"y\":2}", "{\"x\":null,\"y\":2}", "{\"x\":[1],\"y\":2}",
           "{\"x\":{\"a\":1},\"y\":2}", "{\"x\":1e999,\"y\":2}", "{\"x\":-1e39,\"y\":2}",
           "{\"x\":5001,\"y\":2}", "{\"x\":1,\"y\":2,\"pitch\":181}", "{\"x\":1,\"y\":2,\"speed\":0}",
           "{\"x\":1,\"y\":2,\"speed\":361}", "{\"x\":1,\"y\":2,\"speed\":-5}", "{\"cmd\":5}",
           "{\"cmd\":\"grip\",\"open\":1}", "{\"cmd\":\"grip\",\"open\":\"yes\"}",
           "{\"cmd\":\"get\",\"key\":5}", "{\"cmd\":\"set\",\"L1\":\"5\"}", "{\"cmd\":\"set\",\"L1\":true}",
           "{\"cmd\":\"set\",\"L1\":1e999}", "{\"x\":1,\"y\":2,\"id\":-1}", "{\"x\":1,\"y\":2,\"id\":1.5}",
           "{\"x\":1,\"y\":2,\"id\":2147483648}", "{\"x\":1,\"y\":2,\"id\":\"7\"}", "{\"x\":1,\"y\":2,\"id\":1e3}"}) {
    EXPECT_EQ(parse(line), PROTO_BAD_VALUE) << line;
  }
}

TEST(Parse, TooManySettingsInOneSet) {
  std::string line = "{\"cmd\":\"set\"";
  for (int i = 0; i <= PROTO_MAX_SETTINGS; i++) line += std::string(",\"") + (char)('a' + i) + "\":1";
  line += "}";
  ASSERT_LE(line.size(), (size_t)PROTO_LINE_MAX);
  EXPECT_EQ(parse(line), PROTO_BAD_VALUE);
}

TEST(Parse, IdIsKeptForTheErrorReply) {
  proto_request r;
  EXPECT_EQ(parse("{\"x\":1,\"y\":2,\"speed\":0,\"id\":12}", &r), PROTO_BAD_VALUE);
  EXPECT_TRUE(r.has_id);
  EXPECT_EQ(r.id, 12);
  EXPECT_EQ(parse("{\"id\":2147483647,\"cmd\":\"nope\"}", &r), PROTO_UNKNOWN_COMMAND);
  EXPECT_TRUE(r.has_id);
  EXPECT_EQ(r.id, 2147483647);
  EXPECT_EQ(parse("{\"id\":0,\"y\":1}", &r), PROTO_MISSING_VALUE);
  EXPECT_TRUE(r.has_id);
  EXPECT_EQ(r.id, 0);
  EXPECT_EQ(parse("{\"id\":-3,\"y\":1}", &r), PROTO_BAD_VALUE);
  EXPECT_FALSE(r.has_id);
}

TEST(Parse, StatusNamesAreTheWireWords) {
  EXPECT_STREQ(proto_status_name(PROTO_BAD_JSON), "bad_json");
  EXPECT_STREQ(proto_status_name(PROTO_LINE_TOO_LONG), "line_too_long");
  EXPECT_STREQ(proto_status_name(PROTO_UNKNOWN_COMMAND), "unknown_command");
  EXPECT_STREQ(proto_status_name(PROTO_UNKNOWN_KEY), "unknown_key");
  EXPECT_STREQ(proto_status_name(PROTO_MISSING_VALUE), "missing_value");
  EXPECT_STREQ(proto_status_name(PROTO_BAD_VALUE), "bad_value");
  EXPECT_STREQ(proto_status_name(PROTO_UNREACHABLE), "unreachable");
  EXPECT_STREQ(proto_status_name(PROTO_BUSY), "busy");
  EXPECT_STREQ(proto_status_name(PROTO_EEPROM), "eeprom");
  EXPECT_STREQ(proto_status_name(PROTO_PWM_FAULT), "pwm_fault");
  EXPECT_STREQ(proto_status_name(PROTO_INPUT_OVERRUN), "input_overrun");
  EXPECT_EQ(PROTO_INPUT_OVERRUN + 1, PROTO_STATUS_COUNT);
}

// Random bytes and mangled valid lines: the parser must stay inside the line and only
// ever accept what is a well-formed request.
TEST(Parse, GarbageNeverCrashesAndIsRarelyAccepted) {
  std::mt19937 random(1234);
  const std::string seed = "{\"cmd\":\"set\",\"L1\":105,\"x\":1.5e2,\"id\":7}";
  int accepted = 0;
  for (int round = 0; round < 20000; round++) {
    std::string line;
    if (round % 2 == 0) {
      int length = random() % PROTO_LINE_MAX;
      for (int i = 0; i < length; i++) line.push_back((char)(1 + random() % 255));
    } else {
      line = seed;
      for (int edits = 1 + random() % 4; edits > 0; edits--) {
        line[random() % line.size()] = "{}[]<>\":,.-e0 9az\\"[random() % 18];
      }
    }
    proto_request r;
    proto_status status = parse(line, &r);
    ASSERT_LT(status, PROTO_STATUS_COUNT);
    if (status == PROTO_OK) {
      accepted++;
      for (uint8_t s = 0; s < r.setting_count; s++) {
        ASSERT_LE(r.settings[s].name.start + r.settings[s].name.length, (int)line.size());
        ASSERT_TRUE(std::isfinite(r.settings[s].value));
      }
    }
  }
  EXPECT_LT(accepted, 20000 / 4);
}

TEST(Parse, BareHelpAndQuestionMarkAreTheHelpCommand) {
  proto_request r;
  for (const char *line : {"help", "?", " help ", "{\"cmd\":\"help\"}", "<\"cmd\":\"help\",\"id\":3>"}) {
    EXPECT_EQ(parse(line, &r), PROTO_OK) << line;
    EXPECT_EQ(r.command, PROTO_CMD_HELP) << line;
  }
  EXPECT_EQ(parse("helps"), PROTO_BAD_JSON);
  EXPECT_EQ(parse("??"), PROTO_BAD_JSON);
  // A NUL byte is no word separator: "help" NUL "?" is neither word.
  EXPECT_EQ(parse(std::string("help\0?", 6)), PROTO_BAD_JSON);
}

TEST(Parse, JointsByNameInAxisOrderOrByWholeIndex) {
  const char *names[] = {"base", "shoulder", "elbow", "wrist", "roll", "grip"};
  for (uint8_t i = 0; i < 6; i++) {
    proto_request r;
    const std::string by_name = std::string("{\"cmd\":\"joint\",\"joint\":\"") + names[i] + "\",\"deg\":0}";
    ASSERT_EQ(parse(by_name, &r), PROTO_OK) << by_name;
    EXPECT_EQ(r.joint, i) << by_name;
    const std::string by_index = "{\"cmd\":\"joint\",\"joint\":" + std::to_string(i) + ",\"deg\":0}";
    ASSERT_EQ(parse(by_index, &r), PROTO_OK) << by_index;
    EXPECT_EQ(r.joint, i) << by_index;
  }
  // Only a name as written, or a whole number: no other case, no blank, no fraction or
  // exponent, no sign (not even -0), no literal.
  for (const char *bad : {"\"Base\"", "\"\"", "\"grip \"", "\"gripper\"", "-0", "2.0", "2e0", "-1", "true"}) {
    std::string line;
    proto_request r;
    EXPECT_EQ(parse(std::string("{\"cmd\":\"joint\",\"joint\":") + bad + ",\"deg\":0}", &r, &line), PROTO_BAD_VALUE)
        << bad;
    EXPECT_EQ(slice(line, r.error_key), "joint") << bad;
  }
}

TEST(Parse, ASettingsValueIsAnyFiniteNumber) {
  proto_request r;
  ASSERT_EQ(parse("{\"cmd\":\"set\",\"L1\":3.4e38,\"arm_x\":-3.4e38}", &r), PROTO_OK);
  ASSERT_EQ(r.setting_count, 2);
  EXPECT_FLOAT_EQ(r.settings[0].value, 3.4e38f);
  EXPECT_FLOAT_EQ(r.settings[1].value, -3.4e38f);
  // Beyond the largest float the value is infinite: refused, naming its setting.
  std::string line;
  EXPECT_EQ(parse("{\"cmd\":\"set\",\"L1\":1,\"arm_x\":-3.5e38}", &r, &line), PROTO_BAD_VALUE);
  EXPECT_EQ(slice(line, r.error_key), "arm_x");
}

TEST(Parse, BringUpCommandsAndTheirKeys) {
  proto_request r;
  EXPECT_EQ(parse("{\"cmd\":\"joint\",\"joint\":\"elbow\",\"deg\":30}", &r), PROTO_OK);
  EXPECT_EQ(r.command, PROTO_CMD_JOINT);
  EXPECT_EQ(r.joint, 2);
  EXPECT_FLOAT_EQ(r.deg, 30.0f);
  EXPECT_EQ(parse("{\"cmd\":\"joint\",\"joint\":5,\"deg\":-10.5}", &r), PROTO_OK);
  EXPECT_EQ(r.joint, 5);
  EXPECT_EQ(parse("{\"cmd\":\"joint\",\"joint\":6,\"deg\":1}"), PROTO_BAD_VALUE);
  EXPECT_EQ(parse("{\"cmd\":\"joint\",\"joint\":\"knee\",\"deg\":1}"), PROTO_BAD_VALUE);
  EXPECT_EQ(parse("{\"cmd\":\"pulse\",\"ch\":2,\"us\":1500}", &r), PROTO_OK);
  EXPECT_EQ(r.ch, 2);
  EXPECT_FLOAT_EQ(r.us, 1500.0f);
  EXPECT_EQ(parse("{\"cmd\":\"pulse\",\"ch\":2,\"us\":2501}"), PROTO_BAD_VALUE);
  EXPECT_EQ(parse("{\"cmd\":\"pulse\",\"ch\":16,\"us\":1500}"), PROTO_BAD_VALUE);
  EXPECT_EQ(parse("{\"cmd\":\"pulse\",\"ch\":1.5,\"us\":1500}"), PROTO_BAD_VALUE);
  EXPECT_EQ(parse("{\"cmd\":\"pick\",\"x\":1,\"y\":2,\"to\":[150,-20.5]}", &r), PROTO_OK);
  EXPECT_TRUE(proto_has(&r, PROTO_KEY_TO));
  EXPECT_FLOAT_EQ(r.to[0], 150.0f);
  EXPECT_FLOAT_EQ(r.to[1], -20.5f);
  EXPECT_EQ(parse("{\"cmd\":\"pick\",\"x\":1,\"y\":2,\"to\":[150]}"), PROTO_BAD_VALUE);
  EXPECT_EQ(parse("{\"cmd\":\"pick\",\"x\":1,\"y\":2,\"plate\":4}", &r), PROTO_OK);
  EXPECT_EQ(r.plate, 4);
  EXPECT_EQ(parse("{\"cmd\":\"pick\",\"x\":1,\"y\":2,\"plate\":0}"), PROTO_BAD_VALUE);
  EXPECT_EQ(parse("{\"cmd\":\"move\",\"x\":1,\"y\":2}", &r), PROTO_OK);
  EXPECT_EQ(r.command, PROTO_CMD_MOVE);
}

TEST(Parse, AnErrorOfOneKeyNamesIt) {
  proto_request r;
  std::string line;
  EXPECT_EQ(parse("{\"X\":120,\"Y\":80}", &r, &line), PROTO_UNKNOWN_KEY);
  EXPECT_EQ(slice(line, r.error_key), "X");
  EXPECT_EQ(parse("{\"x\":120,\"y\":\"80\"}", &r, &line), PROTO_BAD_VALUE);
  EXPECT_EQ(slice(line, r.error_key), "y");
  EXPECT_EQ(parse("{\"x\":120}", &r, &line), PROTO_MISSING_VALUE);
  EXPECT_EQ(r.error_key.length, 0);
  EXPECT_EQ(r.error_missing, PROTO_KEY_Y);
  EXPECT_STREQ(proto_key_name(r.error_missing), "y");
  EXPECT_EQ(parse("{\"cmd\":7}", &r, &line), PROTO_BAD_VALUE);
  EXPECT_EQ(slice(line, r.error_key), "cmd");
  // Errors of the line as a whole name no key.
  EXPECT_EQ(parse("{\"x\":1,\"x\":2}", &r, &line), PROTO_BAD_JSON);
  EXPECT_EQ(r.error_key.length, 0);
  EXPECT_EQ(r.error_missing, PROTO_KEY_NONE);
}

TEST(Parse, EveryCommandWordAndKeyHasItsName) {
  for (uint8_t c = 0; c < PROTO_COMMAND_COUNT; c++) EXPECT_STRNE(proto_command_name((proto_command)c), "");
  EXPECT_STREQ(proto_command_name(PROTO_CMD_PULSE), "pulse");
  EXPECT_EQ(proto_command_keys(PROTO_CMD_GRIP), PROTO_BIT(OPEN));
  EXPECT_STREQ(proto_key_name(PROTO_KEY_CH), "ch");
  EXPECT_STREQ(proto_status_name(PROTO_INPUT_OVERRUN), "input_overrun");
}
