// Integer trigonometry for the kinematics solvers: binary angles, flash tables.
#include "kin_trig.h"

#ifdef __AVR__
#include <avr/pgmspace.h>
#define KIN_TRIG_TABLE const uint16_t PROGMEM
#define KIN_TRIG_READ(table, index) pgm_read_word(&(table)[index])
#else
#define KIN_TRIG_TABLE const uint16_t
#define KIN_TRIG_READ(table, index) ((table)[index])
#endif

#define KIN_TRIG_SEGMENTS 128  // table steps per quarter turn (and per unit of tangent)

// sin(k/128 * 90 deg) in Q15, k = 0..128, and entry 128 again: the interpolation reads
// one past the quarter with a zero fraction.
static KIN_TRIG_TABLE kin_trig_sine[KIN_TRIG_SEGMENTS + 2] = {
  0, 402, 804, 1206, 1608, 2009, 2411, 2811, 3212, 3612, 4011, 4410,
  4808, 5205, 5602, 5998, 6393, 6787, 7180, 7571, 7962, 8351, 8740, 9127,
  9512, 9896, 10279, 10660, 11039, 11417, 11793, 12167, 12540, 12910, 13279, 13646,
  14010, 14373, 14733, 15091, 15447, 15800, 16151, 16500, 16846, 17190, 17531, 17869,
  18205, 18538, 18868, 19195, 19520, 19841, 20160, 20475, 20788, 21097, 21403, 21706,
  22006, 22302, 22595, 22884, 23170, 23453, 23732, 24008, 24279, 24548, 24812, 25073,
  25330, 25583, 25833, 26078, 26320, 26557, 26791, 27020, 27246, 27467, 27684, 27897,
  28106, 28311, 28511, 28707, 28899, 29086, 29269, 29448, 29622, 29792, 29957, 30118,
  30274, 30425, 30572, 30715, 30853, 30986, 31114, 31238, 31357, 31471, 31581, 31686,
  31786, 31881, 31972, 32058, 32138, 32214, 32286, 32352, 32413, 32470, 32522, 32568,
  32610, 32647, 32679, 32706, 32729, 32746, 32758, 32766, 32768, 32768,
};

// atan(k/128) - (k/128)*pi/4 in binary angle units: the curved part of atan on [0, 1],
// small enough for 16 bits, while the linear part costs one shift; entry 128 twice, as
// the sine's.
static KIN_TRIG_TABLE kin_trig_atan_bow[KIN_TRIG_SEGMENTS + 2] = {
  0, 280, 559, 839, 1117, 1396, 1673, 1949, 2225, 2499, 2772, 3043,
  3312, 3579, 3845, 4108, 4369, 4628, 4883, 5137, 5387, 5634, 5878, 6119,
  6356, 6590, 6820, 7046, 7268, 7486, 7700, 7910, 8116, 8316, 8513, 8704,
  8891, 9072, 9249, 9421, 9587, 9748, 9904, 10055, 10199, 10339, 10472, 10600,
  10722, 10838, 10948, 11052, 11150, 11242, 11328, 11408, 11482, 11549, 11610, 11664,
  11712, 11754, 11789, 11818, 11840, 11856, 11865, 11868, 11864, 11854, 11837, 11813,
  11783, 11746, 11702, 11652, 11595, 11532, 11462, 11386, 11302, 11213, 11116, 11014,
  10904, 10788, 10666, 10537, 10401, 10259, 10111, 9956, 9795, 9628, 9454, 9274,
  9087, 8895, 8696, 8491, 8279, 8062, 7838, 7609, 7373, 7131, 6884, 6630,
  6371, 6106, 5834, 5557, 5275, 4986, 4692, 4392, 4087, 3776, 3460, 3138,
  2810, 2478, 2140, 1796, 1447, 1093, 734, 370, 0, 0,
};

// The quadrant (0..3) of a position in the turn, from its third byte.
static uint8_t kin_trig_quadrant(uint32_t turn_position) { return (uint8_t)((uint8_t)(turn_position >> 16) >> 2); }

#define KIN_TRIG_SEGMENT_BITS 11  // a quarter (2^18 units) in 128 segments of 2^11

// Linear interpolation between entries index and index + 1, rounded; fraction in 1/65536
// steps (index 128 comes with fraction 0). 16 x 16 -> 32-bit products and a whole-word
// shift: cheap on the AVR. Between two entries, so in 16 bits.
static uint16_t kin_trig_interpolate(const uint16_t *table, uint16_t index, uint16_t fraction)
{
  uint16_t low = KIN_TRIG_READ(table, index);
  int16_t rise = (int16_t)(KIN_TRIG_READ(table, index + 1) - low);
  return (uint16_t)(low + (int16_t)(((int32_t)rise * fraction + 32768L) >> 16));
}

// The sine of a position in a quadrant (at most a quarter, 2^18): its segment from the upper
// bytes (a byte move and three shifts, not a 32-bit shift loop), the rest of it the fraction.
KIN_NOINLINE static uint16_t kin_trig_quadrant_sine(uint32_t position)
{
  const uint16_t index = (uint16_t)((uint16_t)(position >> 8) >> (KIN_TRIG_SEGMENT_BITS - 8));
  const uint16_t fraction = (uint16_t)((uint16_t)position << (16 - KIN_TRIG_SEGMENT_BITS));
  return kin_trig_interpolate(kin_trig_sine, index, fraction);
}

// Alone, the sine and cosine are rare (the base over its axis, the free pitch's elbow
// bounds): one table walk for all three keeps the flash of one.
int32_t kin_trig_sin_q15(int32_t angle)
{
  int32_t sine, cosine;
  kin_trig_sincos_q15(angle, &sine, &cosine);
  return sine;
}

int32_t kin_trig_cos_q15(int32_t angle)
{
  int32_t sine, cosine;
  kin_trig_sincos_q15(angle, &sine, &cosine);
  return cosine;
}

void kin_trig_sincos_q15(int32_t angle, int32_t *sine, int32_t *cosine)
{
  uint32_t turn_position = (uint32_t)angle & (KIN_TRIG_TURN - 1);
  uint8_t quadrant = kin_trig_quadrant(turn_position);
  uint32_t in_quadrant = turn_position & (KIN_TRIG_QUARTER - 1);
  // The cosine is the sine a quadrant on: the same table read from the quadrant's far end.
  const uint16_t along = kin_trig_quadrant_sine(in_quadrant);
  const uint16_t back = kin_trig_quadrant_sine(KIN_TRIG_QUARTER - in_quadrant);
  const int32_t s = (quadrant & 1) ? back : along, c = (quadrant & 1) ? along : back;
  *sine = (quadrant & 2) ? -s : s;
  *cosine = ((quadrant + 1) & 2) ? -c : c;
}

// atan of ratio in [0, 1] given in Q15, as a binary angle in [0, 1/8 turn].
static int32_t kin_trig_atan_unit(uint16_t ratio_q15)
{
  return (int32_t)((uint32_t)ratio_q15 << 2) + kin_trig_interpolate(kin_trig_atan_bow, (uint16_t)(ratio_q15 >> 8),
                                                                   (uint16_t)(ratio_q15 << 8));
}

// floor(smaller * 2^steps / larger) for smaller <= larger < 2^16, steps <= 16, by long
// division in 16 bits: a third of the AVR's generic 32-bit division. The remainder stays
// below `larger`; when doubling it carries out of 16 bits it is surely past `larger`, and
// the 16-bit difference wraps back to the right value.
static uint32_t kin_trig_ratio(uint16_t smaller, uint16_t larger, uint8_t steps)
{
  if (smaller >= larger) return 1UL << steps;
  uint16_t remainder = smaller;
  uint16_t quotient = 0;
  for (uint8_t bit = 0; bit < steps; ++bit) {
    const bool carried = (remainder & 0x8000U) != 0;
    remainder = (uint16_t)(remainder << 1);
    quotient = (uint16_t)(quotient << 1);
    if (carried || remainder >= larger) {
      remainder = (uint16_t)(remainder - larger);
      quotient |= 1;
    }
  }
  return quotient;
}

// At most 2^15: 16 bits.
static uint16_t kin_trig_ratio_q15(uint16_t smaller, uint16_t larger) { return (uint16_t)kin_trig_ratio(smaller, larger, 15); }

int32_t kin_trig_fraction_q15(int32_t part, int32_t whole)
{
  const uint16_t size = part < 0 ? (uint16_t)(0U - (uint16_t)part) : (uint16_t)part;
  const uint16_t rounded = (uint16_t)((kin_trig_ratio(size, (uint16_t)whole, 16) + 1) >> 1);  // at most 2^15
  return part < 0 ? -(int32_t)rounded : (int32_t)rounded;
}

int32_t kin_trig_atan2(int32_t y, int32_t x)
{
  uint32_t ax = x < 0 ? 0UL - (uint32_t)x : (uint32_t)x;
  uint32_t ay = y < 0 ? 0UL - (uint32_t)y : (uint32_t)y;
  // Keep the numerator of the ratio below 2^16 so that shifting it by 15 cannot overflow
  // (a vector that is not zero stays so).
  while ((ax | ay) >= 0x10000UL) {
    ax >>= 1;
    ay >>= 1;
  }
  const uint16_t across = (uint16_t)ax, up = (uint16_t)ay;
  if ((across | up) == 0) return 0;
  // Above the diagonal the angle is a quarter turn less the swapped vector's: one ratio
  // and one table walk either way.
  const bool steep = up > across;
  int32_t angle = kin_trig_atan_unit(kin_trig_ratio_q15(steep ? across : up, steep ? up : across));
  if (steep) angle = (int32_t)KIN_TRIG_QUARTER - angle;
  if (x < 0) angle = (int32_t)KIN_TRIG_HALF - angle;
  return y < 0 ? -angle : angle;
}

uint32_t kin_trig_isqrt(uint32_t value)
{
  uint32_t root = 0;
  uint32_t bit = 1UL << 30;  // the highest bit pair at or below the value
  while (bit > value) bit >>= 2;
  while (bit != 0) {
    const uint32_t trial = root + bit;
    root >>= 1;
    if (value >= trial) {
      value -= trial;
      root += bit;
    }
    bit >>= 2;
  }
  return root;
}
