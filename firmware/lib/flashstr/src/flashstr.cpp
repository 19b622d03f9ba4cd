#include "flashstr.h"

bool flash_equals(const char *text, uint8_t length, const char *flash) {
  for (; length != 0; length--) {
    const char c = flash_char(flash++);
    if (c == '\0' || c != *text++) return false;  // a NUL in the text never reads past the word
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
