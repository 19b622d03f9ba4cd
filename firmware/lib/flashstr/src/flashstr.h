// Constant strings and tables live in flash on the AVR (a string literal would
// otherwise be copied into the 2 KB of RAM at boot) and in plain memory natively.
// FLASH_STR("text") is an expression of type `const char *` pointing into flash;
// such pointers are only ever read through flash_char() / flash_byte() / flash_word16() / flash_word32() /
// flash_float() / flash_copy(). A single value is read with its own reader: a copy into
// RAM would need a stack frame for it.
#ifndef HUEPICK_FLASHSTR_H
#define HUEPICK_FLASHSTR_H

#include <stddef.h>
#include <stdint.h>
#include <string.h>

#if defined(__AVR__)
#include <avr/pgmspace.h>
#define FLASH_ATTR PROGMEM
#define FLASH_STR(text) PSTR(text)
static inline char flash_char(const char *flash) { return (char)pgm_read_byte(flash); }
static inline uint8_t flash_byte(const uint8_t *flash) { return pgm_read_byte(flash); }
static inline uint16_t flash_word16(const uint16_t *flash) { return pgm_read_word(flash); }
static inline uint32_t flash_word32(const uint32_t *flash) { return pgm_read_dword(flash); }
static inline float flash_float(const float *flash) { return pgm_read_float(flash); }
static inline void flash_copy(void *ram, const void *flash, size_t size) { memcpy_P(ram, flash, size); }
#else
#define FLASH_ATTR
#define FLASH_STR(text) (text)
static inline char flash_char(const char *flash) { return *flash; }
static inline uint8_t flash_byte(const uint8_t *flash) { return *flash; }
static inline uint16_t flash_word16(const uint16_t *flash) { return *flash; }
static inline uint32_t flash_word32(const uint32_t *flash) { return *flash; }
static inline float flash_float(const float *flash) { return *flash; }
static inline void flash_copy(void *ram, const void *flash, size_t size) { memcpy(ram, flash, size); }
#endif

// The one spelling of "keep this function out of line" in the firmware's own libraries
// (the kinematics has KIN_NOINLINE): for a function whose locals must not add up with its
// caller's on the stack, or whose body LTO would copy into every caller.
#define OUT_OF_LINE __attribute__((noinline))
// And of "no copy specialised for one caller's argument", for a function whose callers all
// pass it the same address: the copy would reach every field at a fixed address, with longer
// instructions than through a pointer (the kinematics has KIN_NOT_SPECIALISED).
#if defined(__clang__)
#define NOT_SPECIALISED  // an attribute clang does not know
#else
#define NOT_SPECIALISED __attribute__((noclone))
#endif

// True when the RAM bytes text[0..length) spell exactly the flash string `flash`.
// One copy for the whole firmware (flashstr.cpp).
bool flash_equals(const char *text, uint8_t length, const char *flash);

// Word n of a word list: one flash string of NUL-terminated words, n below their count.
const char *flash_word(const char *words, uint8_t n);

#endif
