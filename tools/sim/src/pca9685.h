// PCA9685 16-channel PWM controller: register file and I2C slave state machine.
// Knows nothing of simavr: the bus glue feeds it bus events and gets ACK decisions back.
#ifndef UNO_SIM_PCA9685_H
#define UNO_SIM_PCA9685_H

#include <stdint.h>

#define PCA_CHANNELS 16
#define PCA_OSC_HZ 25000000.0

#define PCA_REG_MODE1 0x00
#define PCA_REG_MODE2 0x01
#define PCA_REG_LED0 0x06          // LEDn_ON_L at 0x06 + 4 n
#define PCA_REG_LAST_LED 0x45
#define PCA_REG_ALL_LED 0xFA
#define PCA_REG_PRESCALE 0xFE

#define PCA_MODE1_ALLCALL 0x01
#define PCA_MODE1_SLEEP 0x10
#define PCA_MODE1_AI 0x20
#define PCA_MODE2_OCH 0x08         // outputs change on ACK instead of on STOP
#define PCA_FULL_BIT 0x10          // bit 4 of LEDn_ON_H / LEDn_OFF_H

#define PCA_ALLCALL_ADDR 0x70
#define PCA_GENERAL_CALL 0x00
#define PCA_SWRST_BYTE 0x06

// Called whenever a channel's effective output pulse changes (0 = output low).
typedef void (*pca_pulse_listener)(void *context, int channel, double pulse_us);

typedef struct {
  uint8_t address;                // 7-bit
  uint8_t reg[256];
  uint8_t pointer;                // register the next data byte goes to
  uint8_t selected;               // addressed in the current transfer
  uint8_t reading;                // current transfer is a read
  uint8_t first_byte;             // next written byte is the register pointer
  uint8_t general_call;           // addressed via 0x00 (software reset)
  uint8_t dirty;                  // registers written, outputs not yet latched
  double pulse_us[PCA_CHANNELS];  // effective outputs
  pca_pulse_listener listener;
  void *listener_context;
  uint32_t transfers, bytes_written;
} pca9685;

void pca_init(pca9685 *pca, uint8_t address, pca_pulse_listener listener, void *context);
void pca_power_on_reset(pca9685 *pca);

// Bus events. `address_byte` is the 8-bit SLA+R/W. Return 1 to ACK, 0 to NACK.
int pca_bus_start(pca9685 *pca, uint8_t address_byte);
int pca_bus_write(pca9685 *pca, uint8_t data);
uint8_t pca_bus_read(pca9685 *pca);
// STOP: 1 when it latched new outputs (a write to the chip ended, MODE2.OCH clear).
int pca_bus_stop(pca9685 *pca);

// PWM frame period from the prescaler: (prescale + 1) * 4096 / 25 MHz.
double pca_period_us(const pca9685 *pca);
// The pulse a channel's registers describe right now (0 while asleep or full off).
double pca_channel_pulse_us(const pca9685 *pca, int channel);

#endif
