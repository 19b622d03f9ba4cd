// The Jacobian solvers in fixed point (kin_jacobian_fixed.h): the design of the float ones
// (kin_jacobian.cpp, kinematics.cpp's kin_planar_newton) in integers. Rotated into the
// arm's plane by the base's atan2, the planar block is the damped pseudo-inverse of the
// 2x2 Jacobian of the wrist point by shoulder and elbow (pitch given, the wrist completing
// the joint sum) or of the paper's 2x3 one of the tip (pitch free), eq. 41-46.
//
// Numbers: joint angles binary (kin_trig.h), link vectors and positions in Q20 mm (a Q5
// length times a Q15 sine, exact; below 2^29 for arms up to 512 mm). The damped solve
// step = J^T (J J^T + lambda^2 I)^-1 e spans more range than 32 bits hold, so each stage is
// scaled by a power of two to 14 to 16 significant bits and the shifts are added up: block
// floating point, 16 x 16-bit products and one 32-bit division a step.
#include <string.h>

#include "kin_jacobian_fixed.h"
#include "kin_math_fixed.h"

typedef kin_math_fixed kin_fixed;

#ifndef KIN_FIXED_JACOBIAN_ITERATIONS
#define KIN_FIXED_JACOBIAN_ITERATIONS 32      // the point solver's cap, per start
#endif
#ifndef KIN_FIXED_JACOBIAN_TOLERANCE_MM
#define KIN_FIXED_JACOBIAN_TOLERANCE_MM 0.01f  // the point solver converges this close to the target
#endif
#ifndef KIN_FIXED_LINE_TOLERANCE_MM
#define KIN_FIXED_LINE_TOLERANCE_MM 0.01f      // a line frame ends this close to its point
#endif
#ifndef KIN_FIXED_LINE_REFINEMENTS
#define KIN_FIXED_LINE_REFINEMENTS 6           // Newton steps per frame: a frame's step is small
#endif
#ifndef KIN_FIXED_LINE_MAX_BASE_STEP_DEG
#define KIN_FIXED_LINE_MAX_BASE_STEP_DEG 20    // a line frame turns the base at most this far
#endif
#define KIN_FIXED_COLD_SEEDS 3                 // cold starts, each leaning forward and back
#define KIN_FIXED_POSITION_BITS 20             // positions and link vectors: Q20 mm
static_assert(KIN_FIXED_POSITION_BITS - KIN_FIXED_LENGTH_BITS == 15, "Q5 x Q15 is Q20, back by kin_trig_shift15");
#define KIN_FIXED_MAX_STEP (KIN_TRIG_TURN / 18)  // largest joint change per step: 20 deg
#define KIN_FIXED_STEP_SLACK 146               // 0.05 deg (the closed form's): past a limit by rounding, clamped
#define KIN_FIXED_SIDE_SLACK ((int32_t)(KIN_TRIG_TURN / 360))  // an elbow within 1 deg of straight has no side
#define KIN_FIXED_DEGREES(deg) ((int32_t)((deg) * KIN_TRIG_UNITS_PER_DEGREE + 0.5f))
// 2^20 / (2 pi) = 4 x this: radians to binary units, by a 16-bit factor.
#define KIN_FIXED_RADIAN_QUARTER 41722
// The convergence test compares Q16 millimetres (an error below 0.5 mm squares within 2^31).
#define KIN_FIXED_TEST_SHIFT 4
#define KIN_FIXED_TEST_Q16(mm) ((int32_t)((mm) * 65536.0f + 0.5f))

// What the Newton iteration drives, in the arm's plane (kin_planar_aim in integers).
// Small: the iteration's frames stay within the AVR's 63-byte reach of the frame pointer.
struct kin_fixed_aim {
  int32_t goal[2];      // reach, height (Q20) of the point driven
  int32_t height;       // the target's height (Q5), which the result's miss is measured from
  bool pinned;          // the pitch pinned: the wrist point driven (the chain to it without
                        // its last link), the wrist completing `sum`
  int32_t sum;          // the joint sum the pinned wrist completes (binary)
  uint8_t cap;          // most steps
  int32_t tolerance;    // Q16 mm
  bool strict;          // joints move freely and an end past a limit fails (KIN_JOINT_LIMITS),
                        // instead of being clamped and held
};

// value x 2^exponent (|exponent| < 32): whole bytes first, each a byte move on the AVR
// where a variable 32-bit shift is a loop of single bits; saturated at 2^30 in magnitude
// (a step that large is clamped anyway).
KIN_NOINLINE static int32_t kin_fixed_shift(int32_t value, int8_t exponent)
{
  for (; exponent <= -8; exponent = (int8_t)(exponent + 8)) value >>= 8;
  for (; exponent < 0; ++exponent) value >>= 1;
  for (; exponent > 0; --exponent) {
    if (kin_fixed::magnitude(value) >= (1L << 29)) return value < 0 ? -(1L << 30) : (1L << 30);
    value *= 2;
  }
  return value;
}

// Scales values[] by one power of two so the largest magnitude lies in [2^(bits-1), 2^bits)
// (bits <= 16); returns the exponent: true value = scaled value x 2^exponent.
KIN_NOINLINE static int8_t kin_fixed_fit(int32_t *values, uint8_t count, uint8_t bits)
{
  uint32_t span = 0;  // the OR of the magnitudes has the largest one's bit length
  for (uint8_t k = 0; k < count; ++k) span |= (uint32_t)kin_fixed::magnitude(values[k]);
  if (span == 0) return 0;
  const uint32_t top = 1UL << bits;
  int8_t exponent = 0;
  for (; span >= top << 8; span >>= 8) exponent = (int8_t)(exponent + 8);  // whole bytes first
  for (; span >= top; span >>= 1) ++exponent;
  for (; span < top >> 9; span <<= 8) exponent = (int8_t)(exponent - 8);
  for (; span < top / 2; span <<= 1) --exponent;
  for (uint8_t k = 0; k < count; ++k) values[k] = kin_fixed_shift(values[k], (int8_t)-exponent);
  return exponent;
}

// u . v over two entries, u's `stride` apart, of values fitted within 16 bits: 16 x 16-bit
// products, the AVR's cheap multiply.
KIN_NOINLINE static int32_t kin_fixed_dot2(const int32_t *u, uint8_t stride, const int32_t *v)
{
  return (int32_t)(int16_t)u[0] * (int16_t)v[0] + (int32_t)(int16_t)u[stride] * (int16_t)v[1];
}

// joint += J^T (J J^T + lambda^2 I)^-1 e (binary joint units) for the 2x3 planar Jacobian J
// (Q20 mm per radian; zeroed columns step 0) and the error e (Q20 mm), its largest joint
// change halved until within KIN_FIXED_MAX_STEP. J and e are scaled in place.
KIN_NOINLINE static void kin_fixed_damped_step(int32_t jacobian[2][KIN_JOINTS], int32_t error[2],
                                               int32_t joint[KIN_JOINTS])
{
  int32_t step[KIN_JOINTS];
  const int8_t j_exp = kin_fixed_fit(&jacobian[0][0], 2 * KIN_JOINTS, 14);
  // J J^T as a00, a01, a11: the columns' products summed.
  int32_t normal[3] = {0, 0, 0};
  for (uint8_t k = 0; k < KIN_JOINTS; ++k) {
    const int32_t column[2] = {jacobian[0][k], jacobian[1][k]};
    for (uint8_t e = 0; e < 3; ++e)
      normal[e] += (int32_t)(int16_t)column[e >> 1] * (int16_t)column[(e + 1) >> 1];
  }
  const int8_t a_exp = kin_fixed_fit(normal, 3, 15);
  // The damping: one unit on the diagonal of the matrix scaled to 15 bits, lambda^2 between
  // 2^-15 and 2^-14 of its largest entry (lambda near 1.5 mm for a 350 mm arm). It keeps
  // the matrix positive definite through its rounding and the step bounded at singularities.
  for (uint8_t e = 0; e < 3; e = (uint8_t)(e + 2))
    if (normal[e] < INT16_MAX) ++normal[e];
  // The adjugate's rows: (a11, -a01) and (-a01, a00).
  int32_t adjugate[4] = {normal[2], -normal[1], -normal[1], normal[0]};
  int32_t det = kin_fixed_dot2(normal, 1, adjugate);
  if (det < 1) det = 1;  // a rank-one J J^T whose rounding ate the unit
  const int8_t e_exp = kin_fixed_fit(error, 2, 15);
  int32_t solved[2] = {kin_fixed_dot2(adjugate, 1, error), kin_fixed_dot2(adjugate + 2, 1, error)};
  const int8_t y_exp = kin_fixed_fit(solved, 2, 15);
  for (uint8_t j = 0; j < KIN_JOINTS; ++j) step[j] = kin_fixed_dot2(&jacobian[0][j], KIN_JOINTS, solved);
  const int8_t t_exp = kin_fixed_fit(step, KIN_JOINTS, 15);
  const int8_t d_exp = kin_fixed_fit(&det, 1, 16);
  // radians = step / det x 2^(t + y + e - a - j - d): the Jacobian's Q20 cancels the error's.
  // One division for all three: step / det = (step x 2^30 / det) / 2^30, the reciprocal
  // within (2^14, 2^15], the product taken back by 2^15 before the radian factor.
  const int32_t reciprocal = (1L << 30) / det;
  const int8_t exponent = (int8_t)(t_exp + y_exp + e_exp - a_exp - j_exp - d_exp + 2 - 15);
  int32_t largest = 0;
  for (uint8_t j = 0; j < KIN_JOINTS; ++j) {
    step[j] = kin_fixed_shift(kin_trig_shift15(step[j] * reciprocal) * KIN_FIXED_RADIAN_QUARTER, exponent);
    if (kin_fixed::magnitude(step[j]) > largest) largest = kin_fixed::magnitude(step[j]);
  }
  // The model is linear only nearby.
  for (; largest > (int32_t)KIN_FIXED_MAX_STEP; largest >>= 1)
    for (uint8_t j = 0; j < KIN_JOINTS; ++j) step[j] >>= 1;
  for (uint8_t j = 0; j < KIN_JOINTS; ++j) joint[j] += step[j];
}

// Within the tolerance (Q16 mm).
static bool kin_fixed_close(const int32_t error[2], int32_t tolerance)
{
  const int32_t reach = error[0] >> KIN_FIXED_TEST_SHIFT, height = error[1] >> KIN_FIXED_TEST_SHIFT;
  if (kin_fixed::magnitude(reach) >= (1L << 15) || kin_fixed::magnitude(height) >= (1L << 15)) return false;
  return kin_fixed::squared_norm(reach, height) <= (uint32_t)(tolerance * tolerance);
}

// kin_planar_newton in integers: damped least squares from joint[] (binary, its own start)
// toward `aim`: KIN_OK within its tolerance, else KIN_NOT_CONVERGED after `cap` steps or
// KIN_JOINT_LIMITS (strict); *iterations counts the steps. position[] gets the chain's
// last point (Q20).
KIN_NOINLINE static kin_status kin_fixed_newton(const kin_fixed::Model *m, const kin_fixed_aim *aim,
                                                int32_t joint[KIN_JOINTS], int32_t position[2], uint8_t *iterations)
{
  bool mirrored = false;
  for (uint8_t n = 0;; ++n) {
    // Into the limits, the pinned wrist taking the rest of the joint sum: a joint past a
    // limit is clamped onto it and held there for the step (its column left out, the
    // others take its share). A strict solve moves freely instead and fails if it ends
    // past a limit: its start may lie past one (a frame's new pitch all in the wrist), its
    // end must not.
    uint8_t held = 0, outside = 0;
    for (uint8_t j = 0; j < KIN_JOINTS; ++j) {
      if (aim->pinned && j == 2) joint[2] = kin_fixed::wrap(aim->sum - joint[0] - joint[1]);
      const int32_t inside = joint[j] < m->lower[j] ? m->lower[j] : joint[j] > m->upper[j] ? m->upper[j] : joint[j];
      if (kin_fixed::magnitude(inside - joint[j]) > KIN_FIXED_STEP_SLACK) {
        outside |= (uint8_t)(1 << j);
        if (aim->strict) continue;
        held = outside;
      }
      joint[j] = inside;
    }
    // The error, and the Jacobian; a held joint's column left out. The pinned chain ends
    // at the wrist point: no last link.
    int32_t jacobian[2][KIN_JOINTS], error[2];
    kin_fixed::chain(m, joint, aim->pinned ? 2 : 3, position, jacobian);
    for (uint8_t k = 0; k < KIN_JOINTS; ++k)
      if (held >> k & 1) jacobian[0][k] = jacobian[1][k] = 0;
    error[0] = aim->goal[0] - position[0];
    error[1] = aim->goal[1] - position[1];
    *iterations = n;
    if (kin_fixed_close(error, aim->tolerance)) {
      if (aim->strict && outside) return KIN_JOINT_LIMITS;
      if (!(aim->pinned && (held & 4))) return KIN_OK;
      // The wrist point met, but the pinned wrist held off its share of the sum: the
      // elbow's other side (mirrored about the shoulder-wrist line) meets the point with
      // another sum, once.
      if (!mirrored) {
        mirrored = true;
        joint[0] = kin_fixed::wrap(2 * kin_trig_atan2(aim->goal[0], aim->goal[1]) - joint[0]);
        joint[1] = -joint[1];
        continue;
      }
    }
    if (n == aim->cap) return KIN_NOT_CONVERGED;
    kin_fixed_damped_step(jacobian, error, joint);
  }
}

// The target read and the base turned to the orientation nearest from's base (`line`: at
// most KIN_FIXED_LINE_MAX_BASE_STEP_DEG), into *o; the planar aim at the tip, or with the
// pitch given at the wrist point (Q20), into *aim.
KIN_NOINLINE static kin_status kin_fixed_start(const kin_geometry *g, const kin_target *target, const kin_pose *from,
                                               bool line, kin_fixed_orientation *o, kin_fixed_aim *aim,
                                               const kin_fixed::Model **model)
{
  kin_fixed_input in;
  const kin_status status = kin_fixed_read(g, target, from, &in);
  if (status != KIN_OK) return status;
  kin_fixed_orientation orientation[2];
  const uint8_t count = kin_fixed_orient(g, &in, from, orientation);
  int32_t base = 0, turn = KIN_TRIG_TURN;
  if (from) kin_fixed_angle(from->base, &base);
  for (uint8_t i = 0; i < count; ++i) {
    const int32_t off = kin_fixed::magnitude(orientation[i].base - base);
    if (off < turn) {
      *o = orientation[i];
      turn = off;
    }
  }
  if (count == 0 || (line && turn > KIN_FIXED_DEGREES(KIN_FIXED_LINE_MAX_BASE_STEP_DEG))) return KIN_BASE_RANGE;
  const kin_fixed::Model *m = *model = in.model;
  const uint8_t up = KIN_FIXED_POSITION_BITS - KIN_FIXED_LENGTH_BITS;
  aim->goal[0] = o->reach << up;
  aim->goal[1] = in.height << up;
  aim->height = in.height;
  aim->pinned = target->has_pitch;
  aim->sum = in.pitch + (int32_t)KIN_TRIG_QUARTER;
  if (aim->pinned) {
    int32_t sine, cosine;
    kin_trig_sincos_q15(aim->sum, &sine, &cosine);
    aim->goal[0] -= m->link[2] * sine;
    aim->goal[1] -= m->link[2] * cosine;
  }
  aim->cap = line ? KIN_FIXED_LINE_REFINEMENTS : KIN_FIXED_JACOBIAN_ITERATIONS;
  aim->tolerance = KIN_FIXED_TEST_Q16(line ? KIN_FIXED_LINE_TOLERANCE_MM : KIN_FIXED_JACOBIAN_TOLERANCE_MM);
  aim->strict = line;
  return KIN_OK;
}

// The result of the joints the iteration ended on, whose chain ends at position[] (Q20):
// the tip, or the wrist point then plus the last link.
KIN_NOINLINE static kin_status kin_fixed_finish(const kin_geometry *g, const kin_fixed::Model *m,
                                                const kin_fixed_orientation *o, const kin_fixed_aim *aim,
                                                const int32_t joint[KIN_JOINTS], const int32_t position[2],
                                                kin_result *result)
{
  int32_t tip[2] = {0, 0};
  if (aim->pinned) kin_fixed::polar(m->link[2], aim->sum, &tip[0], &tip[1]);
  for (uint8_t k = 0; k < 2; ++k) tip[k] += kin_trig_shift15(position[k] + (1L << 14));
  return kin_fixed_report(g, o, tip, aim->height, joint, result);
}

// Why an iteration that failed with `status` found no pose: a local iteration proves
// nothing about reachability, so the closed form tells (KIN_OK from it: `status` stands).
KIN_NOINLINE static kin_status kin_fixed_why_not(const kin_geometry *g, const kin_target *target,
                                                 const kin_pose *warm, kin_status status)
{
  kin_result closed;
  const kin_status reachable = kin_solve_fixed(g, target, warm, &closed);
  return reachable != KIN_OK ? reachable : status;
}

// Both solvers' one run from `from` (NULL: the cold seeds): kin_fixed_start, the planar
// chain iterated, the result reported. A line frame (`line`) is strict: pitch given, a
// bounded base turn, the joint limits and the elbow's side kept, a few steps to its
// tolerance.
static kin_status kin_fixed_run(const kin_geometry *g, const kin_target *target, const kin_pose *from, bool line,
                                kin_result *result)
{
  kin_fixed_orientation o;
  kin_fixed_aim aim;
  const kin_fixed::Model *m;
  kin_status status = kin_fixed_start(g, target, from, line, &o, &aim, &m);
  if (status != KIN_OK) return status;
  // From the given pose; cold, from elbows bent 90, 60 and 30 deg, leaning forward and then
  // back (the straight arm is singular): the first that converges.
  int32_t joint[KIN_JOINTS], position[2];
  for (uint8_t attempt = 0; attempt < 2 * KIN_FIXED_COLD_SEEDS; ++attempt) {
    if (from) {
      for (uint8_t j = 0; j < KIN_JOINTS; ++j) kin_fixed_angle(from->joint[j], &joint[j]);  // checked sane
    } else {
      const int32_t bent = KIN_FIXED_DEGREES(30) * (attempt >> 1);
      joint[0] = bent;
      joint[1] = KIN_FIXED_DEGREES(90) - bent;
      joint[2] = KIN_FIXED_DEGREES(90);
      if (attempt & 1)
        for (uint8_t j = 0; j < KIN_JOINTS; ++j) joint[j] = -joint[j];
    }
    const int32_t elbow = joint[1];
    uint8_t used;
    status = kin_fixed_newton(m, &aim, joint, position, &used);
    result->iterations = (uint8_t)(result->iterations + used);
    // A line is followed continuously: the elbow never crosses to its other side.
    if (line && status == KIN_OK && (elbow < 0) != (joint[1] < 0) &&
        kin_fixed::magnitude(joint[1]) > KIN_FIXED_SIDE_SLACK && kin_fixed::magnitude(elbow) > KIN_FIXED_SIDE_SLACK)
      status = KIN_JOINT_LIMITS;
    if (status == KIN_OK || from) break;
  }
  if (status != KIN_OK) return kin_fixed_why_not(g, target, from, status);
  if (line) {  // a frame's pose is all its caller takes
    result->pose.base = o.degrees;
    for (uint8_t j = 0; j < KIN_JOINTS; ++j) result->pose.joint[j] = kin_fixed_degrees(joint[j]);
    return KIN_OK;
  }
  return kin_fixed_finish(g, m, &o, &aim, joint, position, result);
}

kin_status kin_fixed_jacobian_solve(const kin_geometry *geometry, const kin_target *target, const kin_pose *warm,
                                    kin_result *result)
{
  memset(result, 0, sizeof(*result));
  const kin_status status = kin_fixed_run(geometry, target, warm, false, result);
  if (status != KIN_OK) memset(&result->pose, 0, sizeof(result->pose));
  result->status = status;
  return status;
}

kin_status kin_fixed_line_step(const kin_geometry *geometry, const kin_pose *now, const kin_tip *point,
                               kin_pose *next)
{
  if (!now || !next || !point) return KIN_BAD_INPUT;
  *next = *now;
  kin_target target;
  memcpy(&target.x, &point->x, 4 * sizeof(float));
  target.has_pitch = 1;
  kin_result result;
  memset(&result, 0, sizeof(result));
  const kin_status status = kin_fixed_run(geometry, &target, now, true, &result);
  if (status == KIN_OK) *next = result.pose;
  return status;
}
