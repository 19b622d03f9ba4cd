// Fakes of the serial port, the EEPROM and the I2C bus for the controller tests.
#ifndef TEST_CONTROLLER_FAKES_H
#define TEST_CONTROLLER_FAKES_H

#include <map>
#include <string>
#include <vector>

#include "controller.h"

struct fake_world {
  std::string serial_out;
  uint8_t eeprom[1024];
  bool i2c_present = true;           // the board answers
  int i2c_transactions = 0;
  std::map<int, uint16_t> channel_counts;  // last OFF counts per channel of the board
  int channel_writes = 0;

  void reset();
  controller_io io() const;
  // Complete lines written since the last call.
  std::vector<std::string> take_lines();
};

extern fake_world world;

#endif
