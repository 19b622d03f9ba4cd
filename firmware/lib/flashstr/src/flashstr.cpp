#include "flashstr.h"

bool flash_equals(const char *text, uint8_t length, const char *flash) {
  for (; length != 0; length--) {
    if (flash_char(flash++) != *text++) return false;
  }
  return flash_char(flash) == '\0';
}
