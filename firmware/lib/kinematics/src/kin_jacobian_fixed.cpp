// The Jacobian solvers in fixed point (kin_jacobian_fixed.h): kin_jacobian.h's algorithm
// with the integer policy here. Rotated into the arm's plane by the base's atan2, the
// planar block is the damped pseudo-inverse of the 2x2 Jacobian of the wrist point by
// shoulder and elbow (pitch given, the wrist completing the joint sum) or of the paper's
// 2x3 one of the tip (pitch free), eq. 41-46.
//
// Numbers: joint angles binary (kin_trig.h), link vectors and positions in Q20 mm (a Q5
// length times a Q15 sine, exact; below 2^29 for arms up to 512 mm). The damped solve
// step = J^T (J J^T + lambda^2 I)^-1 e spans more range than 32 bits hold, so each stage is
// scaled by a power of two to 14 to 16 significant bits and the shifts are added up: block
// floating point, 16 x 16-bit products and one 32-bit division a step.
#include <string.h>

#include "kin_jacobian.h"
#include "kin_jacobian_fixed.h"
#include "kin_math_fixed.h"

typedef kin_math_fixed kin_fixed;

#define KIN_FIXED_POSITION_BITS 20             // positions and link vectors: Q20 mm
static_assert(KIN_FIXED_POSITION_BITS - KIN_FIXED_LENGTH_BITS == 15, "Q5 x Q15 is Q20, back by kin_trig_shift15");
#define KIN_FIXED_MAX_STEP (KIN_TRIG_TURN / 18)  // largest joint change per step: 20 deg
#define KIN_FIXED_STEP_SLACK 146               // 0.05 deg (the closed form's): past a limit by rounding, clamped
#define KIN_FIXED_DEGREES(deg) ((int32_t)((deg) * KIN_TRIG_UNITS_PER_DEGREE + 0.5f))
// 2^20 / (2 pi) = 4 x this: radians to binary units, by a 16-bit factor.
#define KIN_FIXED_RADIAN_QUARTER 41722
// The convergence test compares Q16 millimetres (an error below 0.5 mm squares within 2^31).
#define KIN_FIXED_TEST_SHIFT 4
#define KIN_FIXED_TEST_Q16(mm) ((int32_t)((mm) * 65536.0f + 0.5f))
static_assert(KIN_FIXED_TEST_Q16(KIN_FIXED_JACOBIAN_TOLERANCE_MM) < (1L << 15) &&
                  KIN_FIXED_TEST_Q16(KIN_FIXED_LINE_TOLERANCE_MM) < (1L << 15),
              "the fixed-point tolerances lie below 0.5 mm");

// value x 2^exponent (|exponent| < 32): whole bytes first, each a byte move on the AVR
// where a variable 32-bit shift is a loop of single bits; saturated at 2^30 in magnitude
// (a step that large is clamped anyway).
KIN_NOINLINE static int32_t kin_fixed_shift(int32_t value, int8_t exponent)
{
  for (; exponent <= -8; exponent = (int8_t)(exponent + 8)) value >>= 8;
  for (; exponent < 0; ++exponent) value >>= 1;
  for (; exponent > 0; --exponent) {
    if (!kin_fixed::magnitude_below(value, 1UL << 29)) return value < 0 ? -(1L << 30) : (1L << 30);
    value *= 2;
  }
  return value;
}

// Scales values[] by one power of two so the largest magnitude lies in [2^(bits-1), 2^bits)
// (bits <= 16); returns the exponent: true value = scaled value x 2^exponent. All zero, they
// stay zero whatever it returns (-bits), and so does every step computed from them.
KIN_NOINLINE static int8_t kin_fixed_fit(int32_t *values, uint8_t count, uint8_t bits)
{
  uint32_t span = 0;  // the OR of the magnitudes has the largest one's bit length
  for (uint8_t k = 0; k < count; ++k) span |= (uint32_t)kin_fixed::magnitude(values[k]);
  // The exponent is the bit length less `bits`: whole bytes first, then single bits.
  int8_t exponent = (int8_t)-bits;
  for (; span >= 256; span >>= 8) exponent = (int8_t)(exponent + 8);
  for (; span != 0; span >>= 1) ++exponent;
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
  // The change is step / det x 2^exponent: the Jacobian's Q20 cancels the error's, each
  // stage fitted below adds its exponent (a numerator's) or takes it away (a denominator's),
  // and 2 - 15 are the radian factor's quarter and the reciprocal's 2^15 (below).
  int8_t exponent = (int8_t)(2 - 15 - kin_fixed_fit(&jacobian[0][0], 2 * KIN_JOINTS, 14));
  // J J^T as a00, a01, a11: the columns' products summed.
  int32_t a00 = 0, a01 = 0, a11 = 0;
  for (uint8_t k = 0; k < KIN_JOINTS; ++k) {
    const int16_t top = (int16_t)jacobian[0][k], bottom = (int16_t)jacobian[1][k];  // the column
    a00 += (int32_t)top * top;
    a01 += (int32_t)top * bottom;
    a11 += (int32_t)bottom * bottom;
  }
  // Laid out as (a11, a01, a00, a01): with a01's sign flipped, the first three are the
  // adjugate's rows (a11, -a01) and (-a01, a00) overlapping, and the last two the row
  // (a00, a01) the determinant takes. A repeated entry leaves the fitted exponent as it is.
  int32_t normal[4] = {a11, a01, a00, a01};
  exponent = (int8_t)(exponent - kin_fixed_fit(normal, 4, 15));
  // The damping: one unit on the diagonal of the matrix scaled to 15 bits, lambda^2 between
  // 2^-15 and 2^-14 of its largest entry (lambda near 1.5 mm for a 350 mm arm). It keeps
  // the matrix positive definite through its rounding and the step bounded at singularities.
  for (uint8_t e = 0; e < 3; e = (uint8_t)(e + 2))
    if (normal[e] < INT16_MAX) ++normal[e];
  int32_t *const adjugate = normal;  // from here on
  adjugate[1] = -adjugate[1];
  int32_t det = kin_fixed_dot2(adjugate, 1, normal + 2);
  if (det < 1) det = 1;  // a rank-one J J^T whose rounding ate the unit
  exponent = (int8_t)(exponent + kin_fixed_fit(error, 2, 15));
  int32_t solved[2] = {kin_fixed_dot2(adjugate, 1, error), kin_fixed_dot2(adjugate + 1, 1, error)};
  exponent = (int8_t)(exponent + kin_fixed_fit(solved, 2, 15));
  for (uint8_t j = 0; j < KIN_JOINTS; ++j) step[j] = kin_fixed_dot2(&jacobian[0][j], KIN_JOINTS, solved);
  exponent = (int8_t)(exponent + kin_fixed_fit(step, KIN_JOINTS, 15));
  exponent = (int8_t)(exponent - kin_fixed_fit(&det, 1, 16));
  // One division for all three: step / det = (step x 2^30 / det) / 2^30, the reciprocal
  // within (2^14, 2^15], the product taken back by 2^15 before the radian factor.
  const int32_t reciprocal = (int32_t)((1UL << 30) / (uint32_t)det);  // both positive: the unsigned division
  int32_t largest = 0;
  for (uint8_t j = 0; j < KIN_JOINTS; ++j) {
    step[j] = kin_fixed_shift(kin_trig_shift15(step[j] * reciprocal) * KIN_FIXED_RADIAN_QUARTER, exponent);
    if (kin_fixed::magnitude(step[j]) > largest) largest = kin_fixed::magnitude(step[j]);
  }
  // The model is linear only nearby: each change halved as often as the largest needs.
  for (uint8_t j = 0; j < KIN_JOINTS; ++j) {
    int32_t change = step[j];
    for (int32_t size = largest; size > (int32_t)KIN_FIXED_MAX_STEP; size >>= 1) change >>= 1;
    joint[j] += change;
  }
}

// Within the tolerance (Q16 mm).
static bool kin_fixed_close(const int32_t error[2], int32_t tolerance)
{
  const int32_t reach = error[0] >> KIN_FIXED_TEST_SHIFT, height = error[1] >> KIN_FIXED_TEST_SHIFT;
  // Each within 16 bits, so that the squares and their sum fit (-2^15 squares to more than
  // any tolerance's square).
  if ((int16_t)reach != reach || (int16_t)height != height) return false;
  return kin_fixed::squared_norm(reach, height) <= (uint32_t)(tolerance * tolerance);
}

struct kin_jacobian_fixed {
  typedef int32_t Angle;      // binary
  typedef int32_t Length;     // Q20 mm
  typedef int32_t Tolerance;  // Q16 mm
  typedef kin_fixed::Model Limits;

  // Small: the iteration's frames stay within the AVR's 63-byte reach of the frame pointer.
  struct Chain {
    const kin_fixed::Model *model;
    uint8_t links;  // 3, or 2 to the wrist point when pinned
  };
  // The fields the solver reads by name first: within the AVR's 63-byte reach of the run's
  // pointer (the rest is reached through pointers of its own).
  struct Input {
    uint8_t count;                         // of orientation[]
    int32_t joint[KIN_JOINTS];             // the iteration's joints (binary)
    int32_t error[2];                      // and their last error (Q20)
    kin_fixed_input in;
    kin_fixed_orientation orientation[2];  // the orientations the base range allows
  };
  typedef const kin_fixed_orientation *Orientation;  // one of the input's, not a copy

  // The Newton iteration's kernels.
  enum { keeps_last_error = 1 };  // the result's tip is the chain's end, the goal less it
  static int32_t wrap(int32_t a) { return kin_fixed::wrap(a); }
  static int32_t clamp(const kin_fixed::Model *m, uint8_t j, int32_t a)
  {
    return a < m->lower[j] ? m->lower[j] : a > m->upper[j] ? m->upper[j] : a;
  }
  static bool held(int32_t inside, int32_t a)
  {
    const int32_t moved = inside - a;
    return moved > KIN_FIXED_STEP_SLACK || moved < -KIN_FIXED_STEP_SLACK;
  }
  static void chain(const Chain *c, const int32_t joint[KIN_JOINTS], const int32_t goal[2], int32_t error[2],
                    int32_t jacobian[2][KIN_JOINTS])
  {
    int32_t position[2];
    kin_fixed::chain(c->model, joint, c->links, position, jacobian);
    error[0] = goal[0] - position[0];
    error[1] = goal[1] - position[1];
  }
  static bool close(const int32_t error[2], int32_t tolerance) { return kin_fixed_close(error, tolerance); }
  static int32_t mirrored_shoulder(const int32_t goal[2], int32_t shoulder)
  {
    return kin_fixed::wrap(2 * kin_trig_atan2(goal[0], goal[1]) - shoulder);
  }
  static void step(const Chain *, int32_t jacobian[2][KIN_JOINTS], int32_t error[2], int32_t joint[KIN_JOINTS])
  {
    kin_fixed_damped_step(jacobian, error, joint);
  }
  template <class Aim>
  static kin_status newton(Input *in, const Aim *aim, int32_t joint[KIN_JOINTS], uint8_t *iterations);

  // The solvers' kernels: the conversions from and to the float interface, the orientation
  // (kin_solve_fixed's), the aim, the result.
  static inline __attribute__((always_inline)) int32_t degrees(float deg) { return KIN_FIXED_DEGREES(deg); }
  static int32_t magnitude(int32_t v) { return kin_fixed::magnitude(v); }
  // The elbow on its other side: the signs differ and both lie more than KIN_ELBOW_SIDE_DEG
  // from straight.
  static bool crossed(int32_t before, int32_t after)
  {
    const int32_t side = degrees(KIN_ELBOW_SIDE_DEG);
    return before > side ? after < -side : before < -side && after > side;
  }
  static int32_t base_of(const kin_pose *from)
  {
    int32_t base = 0;
    if (from) kin_fixed_angle(from->base, &base);  // checked sane
    return base;
  }
  static int32_t base_angle(const Orientation *o) { return (*o)->base; }
  static kin_status read(const kin_geometry *g, const kin_target *target, const kin_pose *from, Input *in)
  {
    const kin_status status = kin_fixed_read(g, target, from, &in->in);
    if (status == KIN_OK) in->count = kin_fixed_orient(g, &in->in, from, in->orientation);
    return status;
  }
  static bool orient(const kin_geometry *, const kin_target *, const kin_pose *, const Input *in, uint8_t turned,
                     Orientation *o)
  {
    if (turned >= in->count) return false;
    *o = &in->orientation[turned];
    return true;
  }
  static void goal(const kin_geometry *, const kin_target *, const Input *in, const Orientation *o, int32_t goal[2])
  {
    const uint8_t up = KIN_FIXED_POSITION_BITS - KIN_FIXED_LENGTH_BITS;
    goal[0] = (*o)->reach << up;
    goal[1] = in->in.height << up;
  }
  static void chain_of(const kin_geometry *, const Input *in, Chain *c)
  {
    c->model = in->in.model;
    c->links = 3;
  }
  static int32_t goal_sum(const kin_target *, const Input *in) { return in->in.pitch + (int32_t)KIN_TRIG_QUARTER; }
  // Q5 x Q15: Q20, exact.
  static void last_link(const Chain *c, int32_t sum, int32_t offset[2])
  {
    int32_t sine, cosine;
    kin_trig_sincos_q15(sum, &sine, &cosine);
    offset[0] = c->model->link[2] * sine;
    offset[1] = c->model->link[2] * cosine;
  }
  static void without_last_link(Chain *c) { c->links = 2; }
  static int32_t tolerance(bool line)
  {
    return KIN_FIXED_TEST_Q16(line ? KIN_FIXED_LINE_TOLERANCE_MM : KIN_FIXED_JACOBIAN_TOLERANCE_MM);
  }
  static int32_t *working_joints(Input *in, kin_pose *) { return in->joint; }
  static void joints_of(const kin_pose *from, int32_t joint[KIN_JOINTS])
  {
    for (uint8_t j = 0; j < KIN_JOINTS; ++j) kin_fixed_angle(from->joint[j], &joint[j]);  // checked sane
  }
  static kin_status closed(const kin_geometry *g, const kin_target *target, const kin_pose *from)
  {
    kin_result closed;
    return kin_solve_fixed(g, target, from, &closed);
  }
  static void pose_of(const Orientation *o, const Input *in, kin_pose *pose)
  {
    pose->base = (*o)->degrees;
    for (uint8_t j = 0; j < KIN_JOINTS; ++j) pose->joint[j] = kin_fixed_degrees(in->joint[j]);
  }
  template <class Run>
  static kin_status report(const kin_geometry *g, const kin_target *, const Run *r, kin_result *result);
};

typedef kin_jacobian<kin_jacobian_fixed> kin_fixed_jacobian;

// Out of line: its frame is off the solver's.
KIN_NOINLINE static kin_status kin_fixed_newton(const kin_fixed::Model *m, const kin_fixed_jacobian::aim *aim,
                                                int32_t joint[KIN_JOINTS], int32_t error[2], uint8_t *iterations)
{
  return kin_fixed_jacobian::newton(m, aim, joint, error, iterations);
}

template <class Aim>
kin_status kin_jacobian_fixed::newton(Input *in, const Aim *aim, int32_t joint[KIN_JOINTS], uint8_t *iterations)
{
  return kin_fixed_newton(in->in.model, aim, joint, in->error, iterations);
}

// The result of the joints the iteration ended on, whose chain ends at the goal less the
// last error (Q20): the tip, or the wrist point then plus the last link.
KIN_NOINLINE static kin_status kin_fixed_finish(const kin_geometry *g, const kin_fixed_jacobian::run *r,
                                                kin_result *result)
{
  const kin_fixed_jacobian::aim *aim = &r->a;
  int32_t tip[2] = {0, 0};
  if (aim->pinned) kin_fixed::polar(r->in.in.model->link[2], aim->sum, &tip[0], &tip[1]);
  for (uint8_t k = 0; k < 2; ++k) tip[k] += kin_trig_shift15(aim->goal[k] - r->in.error[k] + (1L << 14));
  return kin_fixed_report(g, r->orientation, tip, r->in.in.height, r->in.joint, result);
}

template <class Run>
kin_status kin_jacobian_fixed::report(const kin_geometry *g, const kin_target *, const Run *r, kin_result *result)
{
  return kin_fixed_finish(g, r, result);
}

kin_status kin_fixed_jacobian_solve(const kin_geometry *geometry, const kin_target *target, const kin_pose *warm,
                                    kin_result *result)
{
  return kin_fixed_jacobian::point(geometry, target, warm, result);
}

kin_status kin_fixed_jacobian_move(const kin_geometry *geometry, const kin_target *target, const kin_pose *now,
                                   kin_pose *pose)
{
  return kin_fixed_jacobian::move(geometry, target, now, pose);
}

kin_status kin_fixed_line_step(const kin_geometry *geometry, const kin_pose *now, const kin_tip *point,
                               kin_pose *next)
{
  return kin_fixed_jacobian::line(geometry, now, point, next);
}
