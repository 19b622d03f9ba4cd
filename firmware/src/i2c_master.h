// TWI as a polled I2C master that only writes: all the PCA9685 driver needs. Replaces
// Wire, whose slave and receive paths (and their interrupt handler and buffers) the
// firmware never used. Error codes are Wire's, so a wedged bus still becomes a fault.
#ifndef HUEPICK_I2C_MASTER_H
#define HUEPICK_I2C_MASTER_H

#include <stdint.h>

#define I2C_OK 0
#define I2C_ADDRESS_NACK 2
#define I2C_DATA_NACK 3
#define I2C_BUS_ERROR 4
#define I2C_TIMEOUT 5

void i2c_begin(uint32_t clock_hz, uint16_t timeout_us);
// One transaction: start, address + write, the bytes, stop. I2C_OK or an error above;
// after a timeout the TWI is reset, as Wire's setWireTimeout(..., true) does.
uint8_t i2c_write(uint8_t address, const uint8_t *bytes, uint8_t length);

#endif
