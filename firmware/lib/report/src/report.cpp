#include "report.h"

#include <math.h>
#include <string.h>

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
// The higher digits first, by recursion: at most 10 levels (decimals <= 4, units < 2^32),
// no digit buffer.
OUT_OF_LINE static void put_units(uint32_t units, int8_t decimals) {
  uint32_t higher = units / 10u;
  char digit = (char)('0' + (uint8_t)(units % 10u));
  if (higher != 0 || decimals > 0) put_units(higher, (int8_t)(decimals - 1));
  if (decimals == 1) put('.');
  put(digit);
}

void report_text(const char *flash_text) { put_flash(flash_text); }

void report_bool(bool value) { put_flash(value ? PROTO_TRUE : PROTO_FALSE); }

void report_reply_begin(bool ok, bool has_id, int32_t id) {
  put_flash(FLASH_STR("{\"ok\":"));
  report_bool(ok);
  if (has_id) {
    report_key(FLASH_STR("id"));
    report_integer(id);
  }
}

void report_event_begin(const char *flash_name) {
  put_flash(FLASH_STR("{\"event\":"));
  report_string(flash_name);
}

// CRLF: a raw terminal shows each line from its first column.
void report_end(void) { put_flash(FLASH_STR("}\r\n")); }

void report_key(const char *flash_key) {
  put(',');
  report_string(flash_key);
  put(':');
}

void report_string_text(const char *text, uint8_t length) {
  put('"');
  for (; length != 0; length--) put(*text++);
  put('"');
}

void report_key_text(const char *text, uint8_t length) {
  put(',');
  report_string_text(text, length);
  put(':');
}

void report_string(const char *flash_text) {
  put('"');
  put_flash(flash_text);
  put('"');
}

void report_integer(int32_t value) {
  uint32_t magnitude = (uint32_t)value;
  if (value < 0) {
    put('-');
    magnitude = 0u - magnitude;
  }
  put_units(magnitude, 0);
}

static uint32_t float_bits(float value) {
  uint32_t bits;
  memcpy(&bits, &value, sizeof(bits));
  return bits;
}

// Rounded half away from zero at `decimals`; trailing zeros dropped when `trim`.
// Signs and limits are read from the float's bits: for non-negative floats (NaN and
// infinity included) the integer order of the bits is their order.
OUT_OF_LINE static void put_decimal(float value, uint8_t decimals, bool trim) {
  if (decimals > 4) decimals = 4;  // as report.h allows: bounds put_units()' recursion
  float scaled = fabsf(value);
  for (uint8_t i = decimals; i != 0; i--) scaled *= 10.0f;
  if (float_bits(scaled) > 0x4F6E6B28ul) {  // above 4e9 (units no longer fit), NaN
    put_flash(PROTO_NULL);
    return;
  }
  uint32_t units = (uint32_t)(scaled + 0.5f);
  if ((int32_t)float_bits(value) < 0 && units != 0) put('-');  // no "-0.0"
  while (trim && decimals != 0 && units % 10u == 0) {
    units /= 10u;
    decimals--;
  }
  put_units(units, (int8_t)decimals);
}

void report_fixed(float value, uint8_t decimals) { put_decimal(value, decimals, false); }
void report_number(float value, uint8_t decimals) { put_decimal(value, decimals, true); }

void report_fixed_array(const float *values, uint8_t count, uint8_t decimals) {
  for (uint8_t i = 0; i < count; i++) {
    put(i == 0 ? '[' : ',');
    report_fixed(values[i], decimals);
  }
  put(']');
}

void report_integer_array(const uint16_t *values, uint8_t count) {
  for (uint8_t i = 0; i < count; i++) {
    put(i == 0 ? '[' : ',');
    put_units(values[i], 0);
  }
  put(']');
}

void report_error_begin(proto_status status, bool has_id, int32_t id) {
  report_reply_begin(false, has_id, id);
  report_key(FLASH_STR("error"));
  report_string(proto_status_name(status));
}

void report_error(proto_status status, bool has_id, int32_t id, const char *flash_why) {
  report_error_begin(status, has_id, id);
  if (flash_why) {
    report_key(FLASH_STR("why"));
    report_string(flash_why);
  }
  report_end();
}
