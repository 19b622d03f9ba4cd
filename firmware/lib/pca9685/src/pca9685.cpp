#include "pca9685.h"

#include "flashstr.h"

// Register, value: PRESCALE can only be written while the oscillator sleeps; the
// restart waits for the datasheet's 500 µs oscillator start-up. (The prescale itself
// is filled in.)
static const uint8_t init_writes[] FLASH_ATTR = {
    PCA_REG_MODE1, PCA_MODE1_SLEEP | PCA_MODE1_AI, PCA_REG_PRESCALE, 0,
    PCA_REG_MODE2, PCA_MODE2_OUTDRV,               PCA_REG_MODE1,    PCA_MODE1_AI,
    PCA_REG_MODE1, PCA_MODE1_RESTART | PCA_MODE1_AI,
};

uint8_t pca_init(const pca_bus *bus, uint8_t address, uint8_t prescale) {
  uint8_t writes[sizeof(init_writes)];
  flash_copy(writes, init_writes, sizeof(writes));
  writes[3] = prescale;
  for (uint8_t i = 0; i < sizeof(writes); i += 2) {
    if (i == sizeof(writes) - 2) bus->wait_us(500);
    uint8_t error = bus->write(address, &writes[i], 2);
    if (error) return error;
  }
  return 0;
}

// microseconds * 25 / (prescale + 1) counts, `bias` (1/25 µs) added before the division
// rounds it: half a count to the nearest, a count less 1 up, 0 down. At most 4095.
OUT_OF_LINE static uint16_t counts_of(uint16_t microseconds, uint8_t prescale, uint8_t bias) {
  uint32_t counts = ((uint32_t)microseconds * 25u + bias) / ((uint32_t)prescale + 1u);
  return counts > 4095u ? 4095u : (uint16_t)counts;
}

uint16_t pca_counts_from_us(uint16_t microseconds, uint8_t prescale) {
  return counts_of(microseconds, prescale, (uint8_t)((prescale + 1u) / 2u));
}

uint16_t pca_counts_within(uint16_t microseconds, uint16_t min_us, uint16_t max_us, uint8_t prescale) {
  uint16_t counts = pca_counts_from_us(microseconds, prescale);
  // The counts whose pulse lies in the range run from min rounded up to max rounded down.
  // A count's pulse is counts * period / 25 µs: compared by multiplying, the two bounds
  // are divided out only for the rare count that crosses one (this runs for every servo
  // in every frame).
  const uint32_t period = (uint32_t)prescale + 1u;
  if ((uint32_t)counts * period < (uint32_t)min_us * 25u) counts = counts_of(min_us, prescale, prescale);
  // Last, so that never above max wins when no count lies in the range.
  if ((uint32_t)counts * period > (uint32_t)max_us * 25u) counts = counts_of(max_us, prescale, 0);
  return counts;
}

uint8_t pca_write_counts(const pca_bus *bus, uint8_t address, uint8_t channel, uint16_t counts) {
  if (channel >= PCA_CHANNELS) return 4;  // nonzero, as the code of a failed transaction is
  if (counts > 4095u) counts = 4095u;
  uint8_t bytes[5] = {(uint8_t)(PCA_REG_LED0_ON_L + 4u * channel), 0, 0, (uint8_t)(counts & 0xFFu),
                      (uint8_t)(counts >> 8)};
  return bus->write(address, bytes, 5);
}

uint8_t pca_read_counts(const pca_bus *bus, uint8_t address, uint8_t channel, uint16_t *counts) {
  if (channel >= PCA_CHANNELS) return 4;  // nonzero, as the code of a failed transaction is
  uint8_t bytes[2];
  uint8_t error = bus->read(address, (uint8_t)(PCA_REG_LED0_ON_L + 4u * channel + 2u), bytes, 2);
  if (error == 0) *counts = (uint16_t)((bytes[1] & 0x1Fu) << 8 | bytes[0]);
  return error;
}
