#include "pca9685.h"

static uint8_t write_register(const pca_bus *bus, uint8_t address, uint8_t reg, uint8_t value) {
  uint8_t bytes[2] = {reg, value};
  return bus->write(address, bytes, 2);
}

uint8_t pca_init(const pca_bus *bus, uint8_t address, uint8_t prescale) {
  // PRESCALE can only be written while the oscillator sleeps.
  uint8_t error = write_register(bus, address, PCA_REG_MODE1, PCA_MODE1_SLEEP | PCA_MODE1_AI);
  if (error) return error;
  error = write_register(bus, address, PCA_REG_PRESCALE, prescale);
  if (error) return error;
  error = write_register(bus, address, PCA_REG_MODE2, PCA_MODE2_OUTDRV);
  if (error) return error;
  error = write_register(bus, address, PCA_REG_MODE1, PCA_MODE1_AI);
  if (error) return error;
  bus->wait_us(500);  // the datasheet's oscillator start-up time before RESTART
  return write_register(bus, address, PCA_REG_MODE1, PCA_MODE1_RESTART | PCA_MODE1_AI);
}

uint16_t pca_counts_from_us(uint16_t microseconds, uint8_t prescale) {
  uint32_t period = (uint32_t)prescale + 1u;
  uint32_t counts = ((uint32_t)microseconds * 25u + period / 2u) / period;
  return counts > 4095u ? 4095u : (uint16_t)counts;
}

uint8_t pca_write_counts(const pca_bus *bus, uint8_t address, uint8_t channel, uint16_t counts) {
  if (channel >= PCA_CHANNELS) return 4;  // Wire's "other error"
  if (counts > 4095u) counts = 4095u;
  uint8_t bytes[5] = {(uint8_t)(PCA_REG_LED0_ON_L + 4u * channel), 0, 0, (uint8_t)(counts & 0xFFu),
                      (uint8_t)(counts >> 8)};
  return bus->write(address, bytes, 5);
}
