// A human at a serial terminal: any line ending, help, errors that name their key.
#include <gtest/gtest.h>

#include <string>
#include <vector>

#include "controller_test.h"

namespace {

class Terminal : public ControllerTest {
 protected:
  // Bytes as a terminal sends them; the lines answered (take_lines() wants CRLF endings).
  std::vector<std::string> type(const std::string &bytes) {
    for (char c : bytes) controller_receive((uint8_t)c);
    return world.take_lines();
  }
};

}  // namespace

TEST_F(Terminal, EveryEndingGetsOneReplyEndingInCrlf) {
  std::vector<std::string> lines = type("<\"cmd\":\"status\",\"id\":1>\r{\"cmd\":\"status\",\"id\":2}\n"
                                        "{\"cmd\":\"status\",\"id\":3}\r\n");
  ASSERT_EQ(lines.size(), 3u);
  for (int i = 0; i < 3; i++) EXPECT_TRUE(has(lines[i], "{\"ok\":true,\"id\":" + std::to_string(i + 1))) << lines[i];
  EXPECT_TRUE(world.serial_out.empty());  // nothing after the last CRLF
  // A CR now, its LF in a later read: one line.
  EXPECT_EQ(type("{\"cmd\":\"status\"}\r").size(), 1u);
  EXPECT_EQ(type("\n").size(), 0u);
}

TEST_F(Terminal, HelpListsEveryCommandWithItsKeysOnOneLine) {
  std::string expected =
      "{\"ok\":true,\"commands\":[\"move x y z pitch speed line\",\"pick x y z plate to\",\"grip open\",\"home\","
      "\"joint joint deg\",\"pulse ch us\",\"jog dx dy dz dpitch speed\",\"stop\",\"status\",\"help\",\"get key\",\"set\",\"save\",\"defaults\"]}";
  EXPECT_EQ(reply("help"), expected);
  EXPECT_EQ(reply("?"), expected);
  EXPECT_EQ(reply("{\"cmd\":\"help\"}"), expected);
  EXPECT_EQ(reply("{\"cmd\":\"help\",\"id\":4}").substr(0, 19), "{\"ok\":true,\"id\":4,\"");
}

TEST_F(Terminal, AnErrorOfOneKeyNamesIt) {
  EXPECT_EQ(reply("{\"X\":120,\"Y\":80}"), "{\"ok\":false,\"error\":\"unknown_key\",\"key\":\"X\"}");
  EXPECT_EQ(reply("{\"x\":120,\"y\":true,\"id\":3}"), "{\"ok\":false,\"id\":3,\"error\":\"bad_value\",\"key\":\"y\"}");
  EXPECT_EQ(reply("{\"y\":120}"), "{\"ok\":false,\"error\":\"missing_value\",\"key\":\"x\"}");
  EXPECT_EQ(reply("{\"cmd\":\"joint\",\"joint\":1}"), "{\"ok\":false,\"error\":\"missing_value\",\"key\":\"deg\"}");
  EXPECT_EQ(reply("{\"cmd\":\"pulse\",\"ch\":9,\"us\":1500}"), "{\"ok\":false,\"error\":\"bad_value\",\"key\":\"ch\"}");
  EXPECT_EQ(reply("{\"cmd\":\"set\",\"base_min\":2000,\"base_max\":1000}"),
            "{\"ok\":false,\"error\":\"bad_value\",\"why\":\"pulse_outside_range\",\"key\":\"base_min\"}");
  EXPECT_EQ(reply("{\"cmd\":\"set\",\"L1\":100,\"base_lo\":50}"), "{\"ok\":false,\"error\":\"bad_value\",\"why\":\"inconsistent\"}");
  // A line error is the line's: no key.
  EXPECT_EQ(reply("{\"x\":1,\"x\":2}"), "{\"ok\":false,\"error\":\"bad_json\"}");
}
