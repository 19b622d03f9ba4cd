// Pieces shared by the float solvers (kinematics.cpp) and the fixed-point one
// (kin_solve_fixed.cpp). Internal header: included by the solver sources only.
#ifndef HUEPICK_KIN_INTERNAL_H
#define HUEPICK_KIN_INTERNAL_H

#include <stdint.h>
#include "kinematics.h"

#include <string.h>

#include "kin_jacobian_fixed.h"
#include "kin_trig.h"  // KIN_NOINLINE

// For a function whose callers all pass it the same geometry: a copy specialised for that
// address reaches every field at a fixed address, with longer instructions than through a
// pointer.
#if defined(__GNUC__) && !defined(__clang__)
#define KIN_NOT_SPECIALISED __attribute__((noclone))
#else
#define KIN_NOT_SPECIALISED
#endif

#ifndef KIN_AXIS_RADIUS_MM
#define KIN_AXIS_RADIUS_MM 0.05f  // the closed forms: closer to the base axis, the base angle is kept
#endif
#ifndef KIN_ACCEPT_MM
#define KIN_ACCEPT_MM 0.5f       // a solution farther than this from the target is never ok
#endif

// A float's bits, for the checks and conversions that read them directly.
static inline uint32_t kin_float_bits(float value)
{
  uint32_t bits;
  memcpy(&bits, &value, sizeof(bits));
  return bits;
}

// The exponent byte of a float's bits (255: NaN or infinity), put together from its two top
// bytes: a plain `bits >> 23` is a 23-step shift loop on the AVR.
static inline uint8_t kin_float_exponent(uint32_t bits)
{
  return (uint8_t)((uint8_t)((uint8_t)(bits >> 24) << 1) | (uint8_t)((uint8_t)(bits >> 16) >> 7));
}

#define KIN_RANGE_SLACK_DEG 1e-3f  // a joint or base this far past a range end counts as on it
#define KIN_DEG 0.0174532925f   // radians per degree
#define KIN_PI 3.14159265f

// Float helpers of kinematics.cpp, shared with the Jacobian solvers (kin_jacobian_float.h).
// The pitch of a joint sum (deg), within [-180, 180).
static inline float kin_pitch_of(float sum_deg) { return -kin_wrap(90.0f - sum_deg, 180.0f); }
float kin_hypot(float a, float b);
float kin_clamp(float value, float low, float high);
// sin and cos of one angle (rad) for one trigonometric call.
void kin_sincos(float angle, float *sine, float *cosine);
// The reach (row 0) and height (row 1) each joint's part of the chain adds, from that joint
// to the tip (the tip in column 0, the Jacobian's columns): joints in degrees (`per_unit`
// KIN_DEG) or radians (1). Returns the joints' sum, in their unit.
float kin_chain_tails(const float link[3], const float joint[KIN_JOINTS], float per_unit, float tails[2][KIN_JOINTS]);
// Base orientation `turned` (0 facing the target point, 1 leaning back): base angle and signed reach.
bool kin_orient(const kin_geometry *g, const float point[2], const kin_pose *warm, uint8_t turned, float *base,
                float *reach);
// Input validation (KIN_BAD_INPUT), then the table (KIN_BELOW_TABLE).
kin_status kin_check(const kin_geometry *g, const kin_target *target, const kin_pose *warm);

// The closed form of this build: the fixed-point one when built with KIN_FIXED=1
// (tools/build-firmware --ik fixed), else the float one; the same for the Jacobian solvers
// (kin_jacobian.cpp).
#ifndef KIN_FIXED
#define KIN_FIXED 0
#endif
static inline kin_status kin_closed_solve(const kin_geometry *g, const kin_target *target, const kin_pose *warm,
                                          kin_result *result)
{
  return KIN_FIXED ? kin_solve_fixed(g, target, warm, result) : kin_solve(g, target, warm, result);
}

#ifndef KIN_JACOBIAN_TOLERANCE_MM
#define KIN_JACOBIAN_TOLERANCE_MM 0.02f  // the float point solver converges this close to the target
#endif
// How close the build's Jacobian solvers put the tip to their target (the point solver) and
// to their point (a line step), by the float forward kinematics: the fixed-point ones'
// tolerances hold for their table chain.
#define KIN_BUILD_JACOBIAN_MM (KIN_FIXED ? KIN_FIXED_JACOBIAN_TOLERANCE_MM + KIN_FIXED_CHAIN_MM : KIN_JACOBIAN_TOLERANCE_MM)
#define KIN_BUILD_LINE_MM (KIN_FIXED ? KIN_FIXED_LINE_TOLERANCE_MM + KIN_FIXED_CHAIN_MM : KIN_LINE_TOLERANCE_MM)

// The base angle over the axis, where every angle faces the target: the warm pose's
// (or 0), moved into the base range.
float kin_axis_base(const kin_geometry *geometry, const kin_pose *warm);

#endif
