#include "clock.h"

#include <avr/interrupt.h>
#include <avr/io.h>

#if F_CPU != 16000000UL
#error "clock.cpp counts 4 µs ticks: prescaler 64 at 16 MHz"
#endif

static volatile uint16_t overflows;  // every 65536 ticks (262 ms)

ISR(TIMER1_OVF_vect) { overflows++; }

void clock_begin(void) {
  TCCR1A = 0;
  TCCR1B = _BV(CS11) | _BV(CS10);  // normal mode, clk/64
  TIMSK1 = _BV(TOIE1);
}

uint32_t clock_micros(void) {
  uint8_t interrupts = SREG;
  cli();
  uint16_t high = overflows;
  uint16_t low = TCNT1;
  // An overflow not yet counted: TCNT1 wrapped after interrupts were blocked.
  if ((TIFR1 & _BV(TOV1)) && low < 0x8000u) high++;
  SREG = interrupts;
  return ((uint32_t)high << 16 | low) * 4u;
}

void clock_wait_us(uint16_t microseconds) {
  uint32_t start = clock_micros();
  while (clock_micros() - start < microseconds) {
  }
}
