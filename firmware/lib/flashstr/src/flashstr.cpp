#include "flashstr.h"

bool flash_equals(const char *text, uint8_t length, const char *flash) {
  for (; length != 0; length--) {
    if (flash_char(flash++) != *text++) return false;
  }
  return flash_char(flash) == '\0';
}

const char *flash_word(const char *words, uint8_t n) {
  for (; n != 0; n--) {
    while (flash_char(words++) != '\0') {
    }
  }
  return words;
}
