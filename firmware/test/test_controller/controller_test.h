// The fixture the controller suites share: a controller booted on the fake world, lines
// in, the lines it wrote out.
#ifndef TEST_CONTROLLER_CONTROLLER_TEST_H
#define TEST_CONTROLLER_CONTROLLER_TEST_H

#include <gtest/gtest.h>

#include <string>
#include <vector>

#include "controller.h"
#include "fakes.h"

inline bool has(const std::string &line, const std::string &part) { return line.find(part) != std::string::npos; }

class ControllerTest : public ::testing::Test {
 protected:
  void SetUp() override { boot(true); }

  // Boots the controller; `fresh` starts from a blank EEPROM and a present board.
  void boot(bool fresh) {
    if (fresh) world.reset();
    controller_io io = world.io();
    controller_init(&io);
    boot_lines = world.take_lines();
  }

  // Sends one line and returns what came back at once (before any frame).
  std::vector<std::string> send(const std::string &line) {
    for (char c : line) controller_receive((uint8_t)c);
    controller_receive('\n');
    return world.take_lines();
  }

  // The one reply to a line (a test failure if it brought more or none).
  std::string reply(const std::string &line) {
    std::vector<std::string> lines = send(line);
    EXPECT_EQ(lines.size(), 1u) << line;
    return lines.empty() ? "" : lines[0];
  }

  std::vector<std::string> frames(int count) {
    for (int i = 0; i < count; i++) controller_tick();
    return world.take_lines();
  }

  std::vector<uint16_t> pulses() {
    std::vector<uint16_t> p(SETTINGS_SERVOS);
    controller_pulses(p.data());
    return p;
  }

  std::vector<std::string> boot_lines;  // of the last boot()
};

#endif
