#include "i2c_master.h"

#include <avr/io.h>

#include "clock.h"

// TWSR status codes (prescaler bits masked) of a master transmitter.
#define TW_START_SENT 0x08
#define TW_REPEATED_START_SENT 0x10
#define TW_ADDRESS_ACK 0x18
#define TW_ADDRESS_NACK 0x20
#define TW_DATA_ACK 0x28
#define TW_DATA_NACK 0x30

static uint16_t timeout_us;

void i2c_begin(uint32_t clock_hz, uint16_t timeout) {
  timeout_us = timeout;
  PORTC |= _BV(PORTC4) | _BV(PORTC5);  // internal pull-ups on SDA and SCL, as Wire does
  TWSR = 0;
  TWBR = (uint8_t)((F_CPU / clock_hz - 16) / 2);
  TWCR = _BV(TWEN);
}

// Waits until `bit` of TWCR reads `set`; false after the timeout.
static bool wait_for(uint8_t bit, bool set) {
  uint32_t start = clock_micros();
  while (((TWCR & bit) != 0) != set) {
    if (clock_micros() - start > timeout_us) return false;
  }
  return true;
}

static uint8_t status(void) { return TWSR & 0xF8; }

// Like Wire, any acknowledge of this transaction counts, whichever phase it names
// (simavr reports the address ACK as a data ACK).
static uint8_t acknowledge(void) {
  uint8_t code = status();
  if (code == TW_ADDRESS_ACK || code == TW_DATA_ACK) return I2C_OK;
  if (code == TW_ADDRESS_NACK) return I2C_ADDRESS_NACK;
  if (code == TW_DATA_NACK) return I2C_DATA_NACK;
  return I2C_BUS_ERROR;
}

// Sends a start, a byte or a stop (TWCR `action`) and waits for the hardware.
static bool step(uint8_t action) {
  TWCR = (uint8_t)(action | _BV(TWINT) | _BV(TWEN));
  return wait_for(_BV(TWINT), true);
}

static uint8_t transmit(uint8_t address, const uint8_t *bytes, uint8_t length) {
  if (!step(_BV(TWSTA))) return I2C_TIMEOUT;
  if (status() != TW_START_SENT && status() != TW_REPEATED_START_SENT) return I2C_BUS_ERROR;
  // The address (write bit 0) goes first, then the bytes, each acknowledged.
  for (int16_t i = -1; i < length; i++) {
    TWDR = i < 0 ? (uint8_t)(address << 1) : bytes[i];
    if (!step(0)) return I2C_TIMEOUT;
    uint8_t result = acknowledge();
    if (result != I2C_OK) return result;
  }
  return I2C_OK;
}

uint8_t i2c_write(uint8_t address, const uint8_t *bytes, uint8_t length) {
  uint8_t result = transmit(address, bytes, length);
  if (result != I2C_TIMEOUT) {
    TWCR = _BV(TWINT) | _BV(TWEN) | _BV(TWSTO);
    if (wait_for(_BV(TWSTO), false)) return result;
    result = I2C_TIMEOUT;
  }
  // A wedged bus: start the TWI afresh so the next attempt has a chance.
  TWCR = 0;
  TWCR = _BV(TWEN);
  return result;
}
