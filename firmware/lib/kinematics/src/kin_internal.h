// Pieces shared by the float solvers (kinematics.cpp) and the fixed-point one
// (kin_solve_fixed.cpp). Internal header: included by the solver sources only.
#ifndef HUEPICK_KIN_INTERNAL_H
#define HUEPICK_KIN_INTERNAL_H

#include <stdint.h>
#include "kinematics.h"

// For helpers called from several places: LTO would otherwise copy them into each.
#ifndef KIN_NOINLINE
#define KIN_NOINLINE __attribute__((noinline))
#endif

#ifndef KIN_AXIS_RADIUS_MM
#define KIN_AXIS_RADIUS_MM 0.05f  // the closed forms: closer to the base axis, the base angle is kept
#endif
#ifndef KIN_ACCEPT_MM
#define KIN_ACCEPT_MM 0.5f       // a solution farther than this from the target is never ok
#endif

// The exponent byte of a float's bits (255: NaN or infinity), put together from its two top
// bytes: a plain `bits >> 23` is a 23-step shift loop on the AVR.
static inline uint8_t kin_float_exponent(uint32_t bits)
{
  return (uint8_t)((uint8_t)((uint8_t)(bits >> 24) << 1) | (uint8_t)((uint8_t)(bits >> 16) >> 7));
}

// The base angle over the axis, where every angle faces the target: the warm pose's
// (or 0), moved into the base range.
float kin_axis_base(const kin_geometry *geometry, const kin_pose *warm);

#endif
