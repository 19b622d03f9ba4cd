// HuePick firmware entry: only the board glue. The serial port, I2C, EEPROM and a
// microsecond clock are wired to the portable controller (firmware/lib/controller),
// which does everything else. Own small drivers (uart, i2c_master, clock) instead of
// Arduino's Serial, Wire and init()/micros(): only what is used gets flashed.
#include <avr/eeprom.h>
#include <avr/interrupt.h>

#include "clock.h"
#include "controller.h"
#include "i2c_master.h"
#include "motion.h"
#include "uart.h"

#define SERIAL_BAUD 115200
#define I2C_CLOCK_HZ 400000UL
// A PCA9685 transaction takes ~150 µs at 400 kHz; 5 ms means the bus is wedged.
#define I2C_TIMEOUT_US 5000UL

static uint32_t next_frame_us;

static void serial_put(char c) { uart_write((uint8_t)c); }

static uint8_t eeprom_read(uint16_t address) { return eeprom_read_byte((const uint8_t *)address); }
// update skips bytes that already match: a save rewrites only what changed.
static void eeprom_write(uint16_t address, uint8_t value) { eeprom_update_byte((uint8_t *)address, value); }

static void setup(void) {
  clock_begin();
  uart_begin(SERIAL_BAUD);
  i2c_begin(I2C_CLOCK_HZ, I2C_TIMEOUT_US);
  controller_io io;
  io.output = serial_put;
  io.storage.read = eeprom_read;
  io.storage.write = eeprom_write;
  io.bus.write = i2c_write;
  io.bus.wait_us = clock_wait_us;
  controller_init(&io);
  next_frame_us = clock_micros() + MOTION_FRAME_MS * 1000UL;
}

static void loop(void) {
  // Never wait for input: take what has arrived, at most one line per pass, so a
  // burst of lines cannot starve the frame timer.
  for (int16_t byte = uart_read(); byte >= 0; byte = uart_read()) {
    if (controller_receive((uint8_t)byte)) break;
  }
  uint32_t now = clock_micros();
  if ((int32_t)(now - next_frame_us) >= 0) {
    // The next frame is a whole frame after this one, also when this one is late (an
    // IK solve, a long reply): late frames are not replayed, since two steps inside one
    // PWM period would reach the servo as one double step, twice the speed limit.
    next_frame_us = now + MOTION_FRAME_MS * 1000UL;
    controller_tick();
  }
}

int main(void) {
  sei();  // the clock, the UART and the I2C timeout run on interrupts from the start
  setup();
  for (;;) loop();
}
