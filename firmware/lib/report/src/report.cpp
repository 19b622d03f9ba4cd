#include "report.h"

#include <math.h>

#include "flashstr.h"

static report_output output_char;

void report_init(report_output output) { output_char = output; }

static void put(char c) {
  if (output_char) output_char(c);
}

static void put_flash(const char *flash) {
  for (char c = flash_char(flash); c != '\0'; c = flash_char(++flash)) put(c);
}

static void put_unsigned(uint32_t value) {
  char digits[10];
  uint8_t count = 0;
  do {
    digits[count++] = (char)('0' + value % 10u);
    value /= 10u;
  } while (value != 0);
  while (count > 0) put(digits[--count]);
}

void report_reply_begin(bool ok, bool has_id, int32_t id) {
  put_flash(ok ? FLASH_STR("{\"ok\":true") : FLASH_STR("{\"ok\":false"));
  if (has_id) {
    report_key(FLASH_STR("id"));
    report_integer(id);
  }
}

void report_event_begin(const char *flash_name) {
  put_flash(FLASH_STR("{\"event\":"));
  report_string(flash_name);
}

void report_end(void) {
  put('}');
  put('\n');
}

void report_key(const char *flash_key) {
  put(',');
  put('"');
  put_flash(flash_key);
  put('"');
  put(':');
}

void report_key_text(const char *text, uint8_t length) {
  put(',');
  put('"');
  for (uint8_t i = 0; i < length; i++) put(text[i]);
  put('"');
  put(':');
}

void report_string(const char *flash_text) {
  put('"');
  put_flash(flash_text);
  put('"');
}

void report_bool(bool value) { put_flash(value ? FLASH_STR("true") : FLASH_STR("false")); }

void report_integer(int32_t value) {
  if (value < 0) {
    put('-');
    put_unsigned((uint32_t)(-(value + 1)) + 1u);
  } else {
    put_unsigned((uint32_t)value);
  }
}

static uint32_t decimal_scale(uint8_t decimals) {
  uint32_t scale = 1;
  while (decimals-- > 0) scale *= 10u;
  return scale;
}

// Splits |value| into whole and fraction digits at `decimals`; false when unprintable.
static bool split_number(float value, uint8_t decimals, bool *negative, uint32_t *whole,
                         uint32_t *fraction) {
  if (decimals > 4) decimals = 4;
  uint32_t scale = decimal_scale(decimals);
  if (!isfinite(value) || fabsf(value) * (float)scale > 4.0e9f) return false;
  *negative = value < 0.0f;
  uint32_t units = (uint32_t)(fabsf(value) * (float)scale + 0.5f);
  *whole = units / scale;
  *fraction = units % scale;
  if (*whole == 0 && *fraction == 0) *negative = false;  // no "-0.0"
  return true;
}

static void put_fraction(uint32_t fraction, uint8_t digits) {
  char text[4];
  for (uint8_t i = digits; i > 0; i--) {
    text[i - 1] = (char)('0' + fraction % 10u);
    fraction /= 10u;
  }
  for (uint8_t i = 0; i < digits; i++) put(text[i]);
}

void report_fixed(float value, uint8_t decimals) {
  if (decimals > 4) decimals = 4;
  bool negative;
  uint32_t whole, fraction;
  if (!split_number(value, decimals, &negative, &whole, &fraction)) {
    put_flash(FLASH_STR("null"));
    return;
  }
  if (negative) put('-');
  put_unsigned(whole);
  if (decimals > 0) {
    put('.');
    put_fraction(fraction, decimals);
  }
}

void report_number(float value, uint8_t decimals) {
  if (decimals > 4) decimals = 4;
  bool negative;
  uint32_t whole, fraction;
  if (!split_number(value, decimals, &negative, &whole, &fraction)) {
    put_flash(FLASH_STR("null"));
    return;
  }
  while (decimals > 0 && fraction % 10u == 0) {
    fraction /= 10u;
    decimals--;
  }
  if (negative) put('-');
  put_unsigned(whole);
  if (decimals > 0) {
    put('.');
    put_fraction(fraction, decimals);
  }
}

void report_fixed_array(const float *values, uint8_t count, uint8_t decimals) {
  put('[');
  for (uint8_t i = 0; i < count; i++) {
    if (i > 0) put(',');
    report_fixed(values[i], decimals);
  }
  put(']');
}

void report_integer_array(const uint16_t *values, uint8_t count) {
  put('[');
  for (uint8_t i = 0; i < count; i++) {
    if (i > 0) put(',');
    put_unsigned(values[i]);
  }
  put(']');
}

void report_error(proto_status status, bool has_id, int32_t id, const char *flash_why) {
  report_reply_begin(false, has_id, id);
  report_key(FLASH_STR("error"));
  report_string(proto_status_name(status));
  if (flash_why) {
    report_key(FLASH_STR("why"));
    report_string(flash_why);
  }
  report_end();
}
