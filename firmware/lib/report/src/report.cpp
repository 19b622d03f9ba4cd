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

// `units` in decimal with a point before its last `decimals` digits ("0.5" for 5, 1).
static void put_units(uint32_t units, uint8_t decimals) {
  char digits[10];
  uint8_t count = 0;
  do {
    digits[count++] = (char)('0' + units % 10u);
    units /= 10u;
  } while (units != 0 || count <= decimals);
  while (count > 0) {
    if (count == decimals) put('.');
    put(digits[--count]);
  }
}

static void put_unsigned(uint32_t value) { put_units(value, 0); }

void report_reply_begin(bool ok, bool has_id, int32_t id) {
  put_flash(ok ? FLASH_STR("{\"ok\":true") : FLASH_STR("{\"ok\":false"));
  if (has_id) {
    report_key(FLASH_STR("id"));
    report_integer(id);
  }
}

void report_text(const char *flash_text) { put_flash(flash_text); }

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

// Rounded half away from zero at `decimals` (at most 4); trailing zeros dropped when `trim`.
static void put_decimal(float value, uint8_t decimals, bool trim) {
  if (decimals > 4) decimals = 4;
  float scale = 1.0f;
  for (uint8_t i = 0; i < decimals; i++) scale *= 10.0f;
  float scaled = fabsf(value) * scale;
  if (!(scaled <= 4.0e9f)) {  // NaN and infinities too
    put_flash(FLASH_STR("null"));
    return;
  }
  uint32_t units = (uint32_t)(scaled + 0.5f);
  while (trim && decimals > 0 && units % 10u == 0) {
    units /= 10u;
    decimals--;
  }
  if (value < 0.0f && units != 0) put('-');  // no "-0.0"
  put_units(units, decimals);
}

void report_fixed(float value, uint8_t decimals) { put_decimal(value, decimals, false); }
void report_number(float value, uint8_t decimals) { put_decimal(value, decimals, true); }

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
