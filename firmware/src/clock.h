// Microseconds since boot from Timer1, in place of Arduino's init() and micros()
// (which set up all three timers and the ADC for analogWrite/analogRead, unused here).
#ifndef HUEPICK_CLOCK_H
#define HUEPICK_CLOCK_H

#include <stdint.h>

// Starts Timer1; interrupts must be enabled afterwards for the count to run on.
void clock_begin(void);
// Wraps every 2^32 µs (71 minutes) like micros(): compare differences, not values.
uint32_t clock_micros(void);
void clock_wait_us(uint16_t microseconds);

#endif
