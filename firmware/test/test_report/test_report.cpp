#include <gtest/gtest.h>

#include <cmath>
#include <string>

#include "report.h"

namespace {
std::string output;
void capture(char c) { output.push_back(c); }

class Report : public ::testing::Test {
 protected:
  void SetUp() override {
    output.clear();
    report_init(capture);
  }
};
}  // namespace

TEST_F(Report, FixedDecimalsRoundHalfAwayFromZero) {
  report_fixed(12.34f, 1);
  output += ' ';
  report_fixed(-12.35f, 1);
  output += ' ';
  report_fixed(0.04f, 1);
  output += ' ';
  report_fixed(-0.04f, 1);
  output += ' ';
  report_fixed(90.0f, 1);
  output += ' ';
  report_fixed(1500.0f, 0);
  output += ' ';
  report_fixed(-7.0f, 3);
  EXPECT_EQ(output, "12.3 -12.4 0.0 0.0 90.0 1500 -7.000");
}

TEST_F(Report, NumbersDropTrailingZeros) {
  report_number(105.0f, 2);
  output += ' ';
  report_number(11.11f, 2);
  output += ' ';
  report_number(-11.11f, 2);
  output += ' ';
  report_number(-0.5f, 2);
  output += ' ';
  report_number(2.999f, 2);
  output += ' ';
  report_number(64.0f, 0);
  EXPECT_EQ(output, "105 11.11 -11.11 -0.5 3 64");
}

TEST_F(Report, AtMostFourDecimals) {
  report_fixed(1.5f, 9);
  output += ' ';
  report_number(0.123456f, 7);
  output += ' ';
  report_fixed(-0.00004f, 4);
  output += ' ';
  report_number(4000000.0f, 3);
  EXPECT_EQ(output, "1.5000 0.1235 0.0000 4000000");
}

TEST_F(Report, NonFiniteIsNull) {
  report_fixed(NAN, 1);
  output += ' ';
  report_number(INFINITY, 2);
  output += ' ';
  report_fixed(-3e10f, 1);
  EXPECT_EQ(output, "null null null");
}

TEST_F(Report, Integers) {
  report_integer(0);
  output += ' ';
  report_integer(2147483647);
  output += ' ';
  report_integer(-2147483647 - 1);
  EXPECT_EQ(output, "0 2147483647 -2147483648");
}

TEST_F(Report, ReplyWithIdAndArrays) {
  const float angles[] = {1.25f, -2.0f, 3.0f, 45.06f};
  const uint16_t pulses[] = {1500, 500, 2500};
  report_reply_begin(true, true, 7);
  report_key("angles");
  report_fixed_array(angles, 4, 1);
  report_key("pulses");
  report_integer_array(pulses, 3);
  report_key("grip");
  report_string("open");
  report_key("b");
  report_bool(false);
  report_end();
  EXPECT_EQ(output,
            "{\"ok\":true,\"id\":7,\"angles\":[1.3,-2.0,3.0,45.1],\"pulses\":[1500,500,2500],"
            "\"grip\":\"open\",\"b\":false}\n");
}

TEST_F(Report, ErrorAndEventLines) {
  report_error(PROTO_UNREACHABLE, true, 3, "too_far");
  report_error(PROTO_BAD_JSON, false, 0, nullptr);
  report_event_begin("boot");
  report_key_text("fwx", 2);
  report_string("huepick");
  report_end();
  EXPECT_EQ(output,
            "{\"ok\":false,\"id\":3,\"error\":\"unreachable\",\"why\":\"too_far\"}\n"
            "{\"ok\":false,\"error\":\"bad_json\"}\n"
            "{\"event\":\"boot\",\"fw\":\"huepick\"}\n");
}
