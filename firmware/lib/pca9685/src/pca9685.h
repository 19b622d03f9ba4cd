// PCA9685 16-channel PWM driver: just the registers HuePick needs, over an abstract
// I2C bus (the sketch backs it with Wire, tests with a fake that records writes).
#ifndef HUEPICK_PCA9685_H
#define HUEPICK_PCA9685_H

#include <stdint.h>

#define PCA_DEFAULT_ADDRESS 0x40
#define PCA_REG_MODE1 0x00
#define PCA_REG_MODE2 0x01
#define PCA_REG_LED0_ON_L 0x06  // channel n: 4 registers at 0x06 + 4n
#define PCA_REG_PRESCALE 0xFE
#define PCA_MODE1_RESTART 0x80
#define PCA_MODE1_AI 0x20  // register auto-increment
#define PCA_MODE1_SLEEP 0x10
#define PCA_MODE2_OUTDRV 0x04  // totem-pole outputs
#define PCA_CHANNELS 16
// 25 MHz / (4096 * (121 + 1)) = 50.0 Hz, one 20 ms servo frame.
#define PCA_PRESCALE_50HZ 121
#define PCA_OSCILLATOR_KHZ 25000UL

typedef struct {
  // Writes bytes to a 7-bit address in one transaction; 0 on success, else the bus's error
  // code (never 0; what it says is the bus's own).
  uint8_t (*write)(uint8_t address, const uint8_t *bytes, uint8_t length);
  void (*wait_us)(uint16_t microseconds);
  // Reads `length` bytes from register `reg` on (auto-increment as MODE1 says); 0 on
  // success, else the bus's error code (a short read is an error too).
  uint8_t (*read)(uint8_t address, uint8_t reg, uint8_t *bytes, uint8_t length);
} pca_bus;

// Sleep, set the prescale, wake, wait for the oscillator, restart with auto-increment.
// 0 on success, else the failing transaction's code.
uint8_t pca_init(const pca_bus *bus, uint8_t address, uint8_t prescale);

// Pulse width in µs to 12-bit counts with the prescale's real period:
// counts = us * 25 / (prescale + 1), rounded, at most 4095.
uint16_t pca_counts_from_us(uint16_t microseconds, uint8_t prescale);

// The counts for a servo's pulse whose own pulse (counts * (prescale + 1) / 25 µs) is
// inside [min_us, max_us]: the nearest to the asked pulse among those (rounding alone
// can leave the range by up to half a count, 2.44 µs at 50 Hz). Never above max_us: a
// range narrower than one count can fall between two counts, and then it gets the one
// just below it. At most 4095.
uint16_t pca_counts_within(uint16_t microseconds, uint16_t min_us, uint16_t max_us, uint8_t prescale);

// LEDn_ON = 0, LEDn_OFF = counts, in one auto-increment transaction.
uint8_t pca_write_counts(const pca_bus *bus, uint8_t address, uint8_t channel, uint16_t counts);

// LEDn_OFF of a channel: its pulse in counts, above 4095 when the channel is off (the
// full-off bit, 4096, set), in one auto-increment read; 0 on success.
#define PCA_FULL_OFF 0x1000
uint8_t pca_read_counts(const pca_bus *bus, uint8_t address, uint8_t channel, uint16_t *counts);

#endif
