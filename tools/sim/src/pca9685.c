#include "pca9685.h"

#include <string.h>

static int is_led_register(uint8_t r) {
  return (r >= PCA_REG_LED0 && r <= PCA_REG_LAST_LED) || (r >= PCA_REG_ALL_LED && r < PCA_REG_PRESCALE);
}

void pca_power_on_reset(pca9685 *pca) {
  memset(pca->reg, 0, sizeof pca->reg);
  pca->reg[PCA_REG_MODE1] = PCA_MODE1_SLEEP | PCA_MODE1_ALLCALL;
  pca->reg[PCA_REG_MODE2] = 0x04;
  pca->reg[0x02] = 0xE2;  // SUBADR1..3 and ALLCALLADR power-on values
  pca->reg[0x03] = 0xE4;
  pca->reg[0x04] = 0xE8;
  pca->reg[0x05] = 0xE0;
  for (int ch = 0; ch < PCA_CHANNELS; ch++) pca->reg[PCA_REG_LED0 + 4 * ch + 3] = PCA_FULL_BIT;
  pca->reg[PCA_REG_PRESCALE] = 0x1E;
  pca->pointer = 0;
  pca->dirty = 1;
}

void pca_init(pca9685 *pca, uint8_t address, pca_pulse_listener listener, void *context) {
  memset(pca, 0, sizeof *pca);
  pca->address = address;
  pca->listener = listener;
  pca->listener_context = context;
  pca_power_on_reset(pca);
  for (int ch = 0; ch < PCA_CHANNELS; ch++) pca->pulse_us[ch] = 0.0;
  pca->dirty = 0;
}

double pca_period_us(const pca9685 *pca) {
  return (pca->reg[PCA_REG_PRESCALE] + 1) * 4096.0 / (PCA_OSC_HZ / 1e6);
}

double pca_channel_pulse_us(const pca9685 *pca, int channel) {
  if (pca->reg[PCA_REG_MODE1] & PCA_MODE1_SLEEP) return 0.0;
  const uint8_t *led = &pca->reg[PCA_REG_LED0 + 4 * channel];
  if (led[3] & PCA_FULL_BIT) return 0.0;  // full off wins over full on
  if (led[1] & PCA_FULL_BIT) return pca_period_us(pca);
  unsigned on = led[0] | ((led[1] & 0x0F) << 8);
  unsigned off = led[2] | ((led[3] & 0x0F) << 8);
  unsigned counts = (off - on) & 0x0FFF;
  return counts * pca_period_us(pca) / 4096.0;
}

// Outputs change together, as on the chip: at STOP (or at each ACK with MODE2.OCH).
static void latch_outputs(pca9685 *pca) {
  pca->dirty = 0;
  for (int ch = 0; ch < PCA_CHANNELS; ch++) {
    double pulse = pca_channel_pulse_us(pca, ch);
    if (pulse != pca->pulse_us[ch]) {
      pca->pulse_us[ch] = pulse;
      if (pca->listener) pca->listener(pca->listener_context, ch, pulse);
    }
  }
}

static void write_register(pca9685 *pca, uint8_t r, uint8_t value) {
  if (r == PCA_REG_PRESCALE) {
    if (pca->reg[PCA_REG_MODE1] & PCA_MODE1_SLEEP) pca->reg[r] = value;  // ignored while awake
  } else if (r >= PCA_REG_ALL_LED && r < PCA_REG_PRESCALE) {
    for (int ch = 0; ch < PCA_CHANNELS; ch++) pca->reg[PCA_REG_LED0 + 4 * ch + (r - PCA_REG_ALL_LED)] = value;
  } else if (r == PCA_REG_MODE1) {
    pca->reg[r] = value & 0x7F;  // RESTART (bit 7) reads back 0 here: no restart logic modelled
  } else if (r <= PCA_REG_LAST_LED || r == 0xFF) {
    pca->reg[r] = value;
  }
  // 0x46..0xF9 are reserved: writes are ignored
  if (is_led_register(r) || r == PCA_REG_MODE1 || r == PCA_REG_PRESCALE) pca->dirty = 1;
}

static void advance_pointer(pca9685 *pca) {
  if (!(pca->reg[PCA_REG_MODE1] & PCA_MODE1_AI)) return;
  if (pca->pointer == PCA_REG_LAST_LED) pca->pointer = 0;
  else pca->pointer++;  // 0xFF wraps to 0x00
}

int pca_bus_start(pca9685 *pca, uint8_t address_byte) {
  uint8_t address = address_byte >> 1;
  pca->reading = address_byte & 1;
  pca->first_byte = !pca->reading;
  pca->general_call = (address == PCA_GENERAL_CALL && !pca->reading);
  pca->selected = address == pca->address ||
                  (address == PCA_ALLCALL_ADDR && (pca->reg[PCA_REG_MODE1] & PCA_MODE1_ALLCALL)) ||
                  pca->general_call;
  if (pca->selected) pca->transfers++;
  return pca->selected;
}

int pca_bus_write(pca9685 *pca, uint8_t data) {
  if (!pca->selected || pca->reading) return 0;
  pca->bytes_written++;
  if (pca->general_call) {
    if (data == PCA_SWRST_BYTE) pca_power_on_reset(pca);
    return 1;
  }
  if (pca->first_byte) {
    pca->pointer = data;
    pca->first_byte = 0;
    return 1;
  }
  write_register(pca, pca->pointer, data);
  advance_pointer(pca);
  if (pca->reg[PCA_REG_MODE2] & PCA_MODE2_OCH) latch_outputs(pca);
  return 1;
}

uint8_t pca_bus_read(pca9685 *pca) {
  uint8_t r = pca->pointer;
  uint8_t value = (r >= PCA_REG_ALL_LED && r < PCA_REG_PRESCALE) ? 0 : pca->reg[r];
  advance_pointer(pca);
  return value;
}

int pca_bus_stop(pca9685 *pca) {
  int latched = pca->selected && pca->dirty;
  if (latched) latch_outputs(pca);
  pca->selected = 0;
  pca->general_call = 0;
  return latched;
}
