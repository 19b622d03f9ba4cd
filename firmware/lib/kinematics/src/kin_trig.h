// Integer trigonometry of the fixed-point solver.
//
// Angles are binary: KIN_TRIG_TURN units per full turn in an int32_t, so wrapping is
// free and a quarter-wave table with linear interpolation needs only shifts and one
// 16-bit multiply. Tables live in flash on the AVR.
#ifndef HUEPICK_KIN_TRIG_H
#define HUEPICK_KIN_TRIG_H

#include <stdint.h>

// For helpers called from several places: LTO would otherwise copy them into each.
#ifndef KIN_NOINLINE
#define KIN_NOINLINE __attribute__((noinline))
#endif

#define KIN_TRIG_TURN (1UL << 20)
#define KIN_TRIG_HALF (1UL << 19)
#define KIN_TRIG_QUARTER (1UL << 18)
#define KIN_TRIG_UNITS_PER_DEGREE 2912.7111f   // 2^20 / 360

// value / 2^15 rounded down, for |value| < 2^30: as (value << 1) >> 16, whole-byte moves
// where the AVR would otherwise loop fifteen single-bit shifts.
static inline int32_t kin_trig_shift15(int32_t value) { return (int32_t)((uint32_t)value << 1) >> 16; }

// sin and cos in Q15 (32768 = 1.0); worst error about 4.5e-5 (1.5 units, measured over a turn).
int32_t kin_trig_sin_q15(int32_t angle);
int32_t kin_trig_cos_q15(int32_t angle);
// Both at once, for the price of about one.
void kin_trig_sincos_q15(int32_t angle, int32_t *sine, int32_t *cosine);

// Angle of the vector (x, y) from +x, counter-clockwise, in (-HALF, HALF]; atan2(0, 0) = 0.
// Scale-free: any int32 inputs; worst error about 2e-5 rad, up to 8e-5 rad where inputs
// of 2^16 and more lose their low bits.
int32_t kin_trig_atan2(int32_t y, int32_t x);

// part / whole in Q15, rounded, for |part| <= whole, 0 < whole < 2^16: a 16-bit long
// division, a third of a float division's cycles on the AVR.
int32_t kin_trig_fraction_q15(int32_t part, int32_t whole);

// floor(sqrt(value)).
uint32_t kin_trig_isqrt(uint32_t value);

#endif
