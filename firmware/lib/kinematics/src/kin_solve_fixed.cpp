// The fixed-point solver: the algorithm of kin_solve (kin_planar.h), and integers from the
// interface in. The caller's floats are read straight from their bits (validation and
// scaling in one step, no float arithmetic); base angle, reach, range checks, the failure
// reasons and the residual are integer work; floats come back only in the result. The
// geometry is converted once and kept while its bytes stay the same.
#include <stddef.h>
#include <string.h>

#include "kinematics.h"
#include "kin_internal.h"
#include "kin_jacobian_fixed.h"
#include "kin_math_fixed.h"
#include "kin_planar.h"

typedef kin_math_fixed kin_fixed;
typedef kin_planar<kin_fixed> kin_fixed_planar;

#define KIN_FIXED_AXIS_SQUARED 2     // (0.05 mm)^2 in Q10: closer to the base axis the base keeps its angle
#define KIN_FIXED_RANGE_SLACK 3      // binary angle units (0.001 deg) of slack at the base range ends
#define KIN_FIXED_ACCEPT_Q7 64       // KIN_ACCEPT_MM (0.5 mm) in 1/128 mm
#define KIN_FIXED_NEAR_Q5 32768L     // 1024 mm: beyond, far out of reach of any arm the solver takes
#define KIN_FIXED_EXPONENT_LIMIT (127 + 17)  // |value| < 2^17, as kin_solve's input checks
#define KIN_FIXED_MM_MULTIPLIER 32768U       // x 32768 / 2^10: mm to Q5
#define KIN_FIXED_MM_SHIFT 10
#define KIN_FIXED_DEGREE_MULTIPLIER 46603U   // x 46603 / 2^4 = x 2912.69: 2^20 / 360 within 1e-5
#define KIN_FIXED_DEGREE_SHIFT 4
#define KIN_FIXED_LIMIT_SLACK 8              // binary angle units of conversion error allowed at +-180 deg

// value x multiplier / 2^shift, rounded, from the float's bits: its top sixteen
// significant bits times the multiplier, then one shift. A float multiply and conversion
// cost ~550 cycles on the AVR. False for NaN, infinity and |value| >= 2^17.
static bool kin_fixed_scaled(float value, uint16_t multiplier, uint8_t shift, int32_t *out)
{
  const uint32_t bits = kin_float_bits(value);
  const uint8_t exponent = kin_float_exponent(bits);
  if (exponent >= KIN_FIXED_EXPONENT_LIMIT) return false;
  *out = 0;
  // value = mantissa x 2^(exponent - 142), so the result is product / 2^(142 + shift - exponent).
  const uint8_t right = (uint8_t)(142 + shift - exponent);
  if (right > 32) return true;  // below one unit, zero (exponent 0) included
  const uint16_t mantissa = (uint16_t)(((bits >> 8) & 0x7FFF) | 0x8000);
  const uint32_t product = (uint32_t)mantissa * multiplier;
  const int32_t rounded = (int32_t)(((product >> (right - 1)) + 1) >> 1);
  *out = (bits >> 31) ? -rounded : rounded;
  return true;
}

static bool kin_fixed_mm(float mm, int32_t *out)
{
  return kin_fixed_scaled(mm, KIN_FIXED_MM_MULTIPLIER, KIN_FIXED_MM_SHIFT, out);
}

bool kin_fixed_angle(float degrees, int32_t *out)
{
  return kin_fixed_scaled(degrees, KIN_FIXED_DEGREE_MULTIPLIER, KIN_FIXED_DEGREE_SHIFT, out);
}

// The geometry in integers, checked as kin_solve checks it (and the arm at most 512 mm).
// The frame's first six fields follow the geometry's order (base_h to base_max).
struct kin_fixed_frame {
  int32_t base_h, arm_x, arm_y;  // Q5
  int32_t yaw, base_min, base_max, default_pitch;  // binary angles
  int32_t arm;                   // L1 + L2 + L3 (Q5)
};

#define KIN_FIXED_FIELDS 16        // the floats of a kin_geometry
#define KIN_FIXED_LENGTH_FIELDS 6  // L1 to arm_y are lengths, the rest angles

// Where the geometry's field k goes: L1 to L3 and the joint limits (joint_min, then
// joint_max) into the chain's model, base_h to base_max and default_pitch into the frame.
static int32_t *kin_fixed_field(kin_fixed::Model *m, kin_fixed_frame *f, uint8_t k)
{
  if (k < 3) return &m->link[k];
  if (k < 9) return &f->base_h + (k - 3);
  if (k < 9 + KIN_JOINTS) return &m->lower[k - 9];
  if (k < 9 + 2 * KIN_JOINTS) return &m->upper[k - 9 - KIN_JOINTS];
  return &f->default_pitch;
}

// All fields in one loop, in the geometry's order: one conversion call site, not sixteen.
KIN_NOINLINE static bool kin_fixed_geometry(const kin_geometry *g, kin_fixed::Model *m, kin_fixed_frame *f)
{
  static_assert(sizeof(kin_geometry) == KIN_FIXED_FIELDS * sizeof(float), "kin_geometry is all floats");
  static_assert(offsetof(kin_fixed_frame, default_pitch) == 6 * sizeof(int32_t), "frame starts like the geometry");
  const uint8_t *field = (const uint8_t *)g;
  for (uint8_t k = 0; k < KIN_FIXED_FIELDS; ++k) {
    float number;
    memcpy(&number, field + k * sizeof(float), sizeof(number));
    const bool length = k < KIN_FIXED_LENGTH_FIELDS;
    if (!kin_fixed_scaled(number, length ? KIN_FIXED_MM_MULTIPLIER : KIN_FIXED_DEGREE_MULTIPLIER,
                          length ? KIN_FIXED_MM_SHIFT : KIN_FIXED_DEGREE_SHIFT, kin_fixed_field(m, f, k)))
      return false;
  }
  const int32_t one_mm = 1L << KIN_FIXED_LENGTH_BITS;
  int32_t arm = 0;
  for (uint8_t k = 0; k < 3; ++k) {
    if (m->link[k] < one_mm) return false;
    arm += m->link[k];
  }
  if (arm > KIN_FIXED_MAX_ARM_MM * one_mm) return false;
  f->arm = arm;
  if (f->base_min > f->base_max || f->base_max - f->base_min > (int32_t)KIN_TRIG_TURN + KIN_FIXED_LIMIT_SLACK) return false;
  for (uint8_t j = 0; j < KIN_JOINTS; ++j) {
    if (m->lower[j] > m->upper[j] || m->lower[j] < -(int32_t)KIN_TRIG_HALF - KIN_FIXED_LIMIT_SLACK ||
        m->upper[j] > (int32_t)KIN_TRIG_HALF + KIN_FIXED_LIMIT_SLACK)
      return false;
  }
  return true;
}

// The last geometry converted, kept with its integers: a caller keeps one geometry for
// many solves, and comparing its 64 bytes costs a tenth of converting and checking it.
// Compared by content, so a geometry changed in place is converted again.
static kin_geometry kin_fixed_cached_geometry;
static kin_fixed::Model kin_fixed_cached_model;
static kin_fixed_frame kin_fixed_cached_frame;
static bool kin_fixed_cache_valid;

static bool kin_fixed_prepared_geometry(const kin_geometry *g)
{
  if (kin_fixed_cache_valid && memcmp(g, &kin_fixed_cached_geometry, sizeof(*g)) == 0) return true;
  kin_fixed_cache_valid = kin_fixed_geometry(g, &kin_fixed_cached_model, &kin_fixed_cached_frame);
  if (kin_fixed_cache_valid) memcpy(&kin_fixed_cached_geometry, g, sizeof(*g));
  return kin_fixed_cache_valid;
}

// Finite and below 2^17 in magnitude, as kin_fixed_scaled takes them.
static bool kin_fixed_sane(float value)
{
  return kin_float_exponent(kin_float_bits(value)) < KIN_FIXED_EXPONENT_LIMIT;
}

// The base, then the joints: consecutive floats.
static bool kin_fixed_pose_sane(const kin_pose *pose)
{
  for (uint8_t k = 0; k <= KIN_JOINTS; ++k)
    if (!kin_fixed_sane((&pose->base)[k])) return false;
  return true;
}

// Below the table: negative, and not -0.
static bool kin_fixed_negative(float value)
{
  const uint32_t bits = kin_float_bits(value);
  return (bits >> 31) && (bits << 1) != 0;
}

// value / 2^fraction_bits as a float: the conversion, then the exponent lowered, exact
// and without the ~150-cycle float multiply of the AVR. The exponent's field starts at bit
// 23: seven bits into the upper half-word, so the shift is a 16-bit one and byte moves.
KIN_NOINLINE static float kin_fixed_to_float(int32_t value, uint8_t fraction_bits)
{
  float converted = (float)value;
  if (value == 0) return converted;
  uint32_t bits = kin_float_bits(converted);
  bits -= (uint32_t)(uint16_t)(fraction_bits << 7) << 16;
  memcpy(&converted, &bits, sizeof(bits));
  return converted;
}

// A joint angle or pitch (within half a turn) to degrees: x 360 / 2^20 is x 45 / 2^17,
// one integer multiply and the exponent.
KIN_NOINLINE float kin_fixed_degrees(int32_t angle) { return kin_fixed_to_float(angle * 45, 17); }

// The base angle (binary) equal to `heading` modulo a turn within the base range, if any.
KIN_NOINLINE static bool kin_fixed_fit_base(int32_t heading, int32_t *base)
{
  const int32_t low = kin_fixed_cached_frame.base_min - KIN_FIXED_RANGE_SLACK;
  const int32_t high = kin_fixed_cached_frame.base_max + KIN_FIXED_RANGE_SLACK;
  if (heading < low) heading += (int32_t)KIN_TRIG_TURN;
  else if (heading > high) heading -= (int32_t)KIN_TRIG_TURN;
  if (heading < low || heading > high) return false;
  *base = heading;
  return true;
}

// The pitch of the joints (binary) in degrees: binary angles wrap at a turn, so it is
// reported within one, [-180, 180).
KIN_NOINLINE static float kin_fixed_pitch(const int32_t joint[3])
{
  const int32_t pitch = joint[0] + joint[1] + joint[2] - (int32_t)KIN_TRIG_QUARTER;
  const uint32_t in_turn = (uint32_t)pitch & (KIN_TRIG_TURN - 1);
  return kin_fixed_degrees(in_turn >= KIN_TRIG_HALF ? (int32_t)(in_turn - KIN_TRIG_TURN) : (int32_t)in_turn);
}

// The world position of a planar tip (reach, height; Q5) into xyz[]: the base axis plus the
// reach along the world direction of positive reach (toward[]: x, y in Q15), the shoulder
// axis plus the height. Each a Q20 millimetre offset, below 2^30 for arms up to 512 mm;
// the pitch of the joints.
KIN_NOINLINE static void kin_fixed_place(const kin_geometry *g, const int32_t planar[2], const int32_t toward[2],
                                         const int32_t joint[3], float xyz[3], float *pitch)
{
  for (uint8_t k = 0; k < 3; ++k) {
    const int32_t offset = k == 2 ? planar[1] * (1L << 15) : planar[0] * toward[k];
    // The geometry's base_h, arm_x, arm_y are consecutive: the origins of z, x, y.
    xyz[k] = (&g->base_h)[k == 2 ? 0 : k + 1] + kin_fixed_to_float(offset, KIN_FIXED_LENGTH_BITS + 15);
  }
  *pitch = kin_fixed_pitch(joint);
}

// Fills the result from the solved joints and the tip the chain computed (Q5); the world
// position is the tip's reach along the orientation's direction of positive reach.
KIN_NOINLINE kin_status kin_fixed_report(const kin_geometry *g, const kin_fixed_orientation *o, const int32_t tip[2],
                                         int32_t height, const int32_t joint[3], kin_result *result)
{
  result->pose.base = o->degrees;
  for (uint8_t j = 0; j < KIN_JOINTS; ++j) result->pose.joint[j] = kin_fixed_degrees(joint[j]);
  kin_fixed_place(g, tip, &o->toward_x, joint, &result->x, &result->pitch);
  // The miss is in the plane (the reach is along the target's direction): Q5 squared
  // times 16 is Q14, its root Q7.
  const int32_t miss_reach = tip[0] - o->reach, miss_height = tip[1] - height;
  const uint32_t miss_q7 = kin_trig_isqrt(kin_fixed::squared_norm(miss_reach, miss_height) * 16);
  result->residual = kin_fixed_to_float((int32_t)miss_q7, 7);
  result->status = miss_q7 <= KIN_FIXED_ACCEPT_Q7 ? KIN_OK : KIN_NOT_CONVERGED;
  return result->status;
}

static_assert(offsetof(kin_target, z) == 2 * sizeof(float) && offsetof(kin_fixed_input, height) ==
                  offsetof(kin_fixed_input, x) + 2 * sizeof(int32_t),
              "x, y and z (height) consecutive in the target and the input");

// Out of line: inlined, its locals and the solver's share one frame, past the 63 bytes the
// AVR reaches from the frame pointer in one instruction.
KIN_NOINLINE kin_status kin_fixed_read(const kin_geometry *g, const kin_target *target, const kin_pose *warm,
                                       kin_fixed_input *in)
{
  if (!g || !target || !kin_fixed_prepared_geometry(g)) return KIN_BAD_INPUT;
  const kin_fixed::Model &model = kin_fixed_cached_model;
  const kin_fixed_frame &frame = kin_fixed_cached_frame;
  int32_t *place = &in->x;  // x, y, height, as the target's x, y, z
  for (uint8_t k = 0; k < 3; ++k)
    if (!kin_fixed_mm((&target->x)[k], &place[k])) return KIN_BAD_INPUT;
  if (target->has_pitch ? !kin_fixed_angle(target->pitch, &in->pitch) : (in->pitch = frame.default_pitch, false))
    return KIN_BAD_INPUT;
  if (warm && !kin_fixed_pose_sane(warm)) return KIN_BAD_INPUT;
  if (kin_fixed_negative(target->z)) return KIN_BELOW_TABLE;
  // From the base axis and the shoulder: the frame's base_h, arm_x, arm_y are its first three.
  for (uint8_t k = 0; k < 3; ++k) {
    place[k] -= (&frame.base_h)[k == 2 ? 0 : k + 1];
    if (kin_fixed::magnitude(place[k]) >= KIN_FIXED_NEAR_Q5) return KIN_TOO_FAR;
  }
  const int32_t total = frame.arm + 1;
  in->across_squared = kin_fixed::squared_norm(in->x, in->y);
  if (in->across_squared + (uint32_t)(in->height * in->height) > (uint32_t)(total * total)) return KIN_TOO_FAR;
  in->model = &model;
  return KIN_OK;
}

static_assert(offsetof(kin_fixed_orientation, toward_y) == offsetof(kin_fixed_orientation, reach) + 2 * sizeof(int32_t),
              "reach, toward_x and toward_y consecutive");

uint8_t kin_fixed_orient(const kin_geometry *g, const kin_fixed_input *in, const kin_pose *warm,
                         kin_fixed_orientation orientation[2])
{
  const kin_fixed_frame &frame = kin_fixed_cached_frame;
  const int32_t x = in->x, y = in->y, yaw = frame.yaw;
  if (in->across_squared <= KIN_FIXED_AXIS_SQUARED) {
    // Above the axis every base angle is right: keep the current one and reach along it.
    kin_fixed_orientation *o = &orientation[0];
    o->degrees = kin_axis_base(g, warm);
    kin_fixed_angle(o->degrees, &o->base);  // sane: a warm base checked, or a range end
    const int32_t heading = yaw + o->base;
    kin_trig_sincos_q15(heading, &o->toward_y, &o->toward_x);
    o->reach = kin_trig_shift15(x * o->toward_x + y * o->toward_y + (1L << 14));
    return 1;
  }
  const int32_t reach = kin_fixed::root(in->across_squared);
  // The reach and its world direction, as the orientation's reach, toward_x, toward_y
  // (|x|, |y| <= reach < 2^15: the arm is at most 512 mm).
  int32_t along[3] = {reach, kin_trig_fraction_q15(x, reach), kin_trig_fraction_q15(y, reach)};
  // Facing the target, then turned half a turn with the arm leaning back (a negative
  // reach, away from where `toward` points).
  int32_t heading = kin_fixed_planar::wrap(kin_trig_atan2(y, x) - yaw);
  uint8_t count = 0;
  for (uint8_t turned = 0; turned < 2; ++turned) {
    kin_fixed_orientation *o = &orientation[count];
    if (kin_fixed_fit_base(heading, &o->base)) {
      // The base range may lie anywhere (|deg| < 2^17): a float multiply, not x 45.
      o->degrees = kin_fixed::angle_to_degrees(o->base);
      memcpy(&o->reach, along, sizeof(along));
      ++count;
    }
    for (uint8_t k = 0; k < 3; ++k) along[k] = -along[k];
    heading = kin_fixed_planar::wrap(heading + (int32_t)KIN_TRIG_HALF);
  }
  return count;
}

static kin_status kin_fixed_solve(const kin_geometry *g, const kin_target *target, const kin_pose *warm,
                                  kin_result *result)
{
  kin_fixed_input in;
  const kin_status status = kin_fixed_read(g, target, warm, &in);
  if (status != KIN_OK) return status;
  kin_fixed_planar::problem problem;
  memset(&problem, 0, sizeof(problem));
  problem.model = in.model;
  problem.height = in.height;
  problem.goal_sum = in.pitch + (int32_t)KIN_TRIG_QUARTER;
  problem.has_pitch = target->has_pitch ? 1 : 0;
  if (warm) problem.warm_elbow = warm->joint[1] >= 0 ? 1 : -1;
  kin_fixed_orientation orientation[2];
  const uint8_t count = kin_fixed_orient(g, &in, warm, orientation);
  if (count == 0) return KIN_BASE_RANGE;
  for (const kin_fixed_orientation *o = orientation; o < orientation + count; ++o) {
    problem.reach = o->reach;
    int32_t joint[3];
    if (kin_fixed_planar::solve(&problem, joint)) return kin_fixed_report(g, o, problem.tip, problem.height, joint, result);
  }
  problem.reach = orientation[0].reach;
  return kin_fixed_planar::classify(&problem, problem.has_pitch);
}

kin_status kin_solve_fixed(const kin_geometry *geometry, const kin_target *target, const kin_pose *warm,
                           kin_result *result)
{
  memset(result, 0, sizeof(*result));
  kin_status status = kin_fixed_solve(geometry, target, warm, result);
  result->status = status;
  return status;
}

void kin_fixed_tip_of(const kin_geometry *geometry, const kin_pose *pose, kin_tip *tip)
{
  int32_t angle[1 + KIN_JOINTS];  // base, then the joints
  bool sane = kin_fixed_prepared_geometry(geometry);
  for (uint8_t k = 0; k <= KIN_JOINTS && sane; ++k) sane = kin_fixed_angle((&pose->base)[k], &angle[k]);
  if (!sane) {
    for (uint8_t k = 0; k < 4; ++k) (&tip->x)[k] = __builtin_nanf("");  // x, y, z, pitch
    return;
  }
  int32_t planar[2], toward[2];  // toward: x, y
  kin_fixed::tip(&kin_fixed_cached_model, angle + 1, planar);
  kin_trig_sincos_q15(kin_fixed_cached_frame.yaw + angle[0], &toward[1], &toward[0]);
  kin_fixed_place(geometry, planar, toward, angle + 1, &tip->x, &tip->pitch);
}
