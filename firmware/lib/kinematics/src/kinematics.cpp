// HuePick kinematics: conventions, forward kinematics, base angle, and the float solvers
// (kin_solve, the closed form the firmware links by default, and kin_solve_dls).
//
// kin_solve is the closed form of kin_planar.h (the algorithm kin_solve_fixed shares) with
// the float number policy of kin_math_float.h, avr-libc's libm on the AVR. The result is
// the closed form's own: its tip is the target itself (over the axis, the axis point, the
// miss in the residual), up to rounding and to clamping a joint a rounding past its limit
// onto it (KIN_LIMIT_SLACK_RAD, at most 0.02 mm), so no forward kinematics checks it. The
// base orientations (facing, then leaning back) are one routine, kin_orient_within: the
// closed form takes a target within KIN_AXIS_RADIUS_MM of the base axis as on it
// (kin_orient), kin_solve_dls only one exactly on it. A failure is told by the closed
// form's classify.
// On the AVR every float operation is a call with its operands loaded and stored around
// it: helpers are kept out of line and the code written in loops. Hoisting loop
// invariants (float constants, limits) into registers, or sinking computations toward
// their uses, makes the code spill around every float call, so both are off.
#ifdef __AVR__
#pragma GCC optimize("no-move-loop-invariants,no-tree-sink")
#endif

#include "kinematics.h"

#include <math.h>
#include <stddef.h>
#include <string.h>

#include "kin_internal.h"
#include "kin_jacobian_fixed.h"
#include "kin_jacobian_float.h"
#include "kin_math_float.h"
#include "kin_planar.h"

#ifndef KIN_DLS_TOLERANCE_MM
#define KIN_DLS_TOLERANCE_MM 0.03f  // kin_solve_dls stops this close to the target
#endif
#ifndef KIN_DAMPING_FRACTION
#define KIN_DAMPING_FRACTION 0.005f  // DLS damping as a fraction of the total arm length
#endif
#ifndef KIN_MAX_STEP_DEG
#define KIN_MAX_STEP_DEG 20.0f       // largest joint change per damped Newton step
#endif

// kin_solve_dls's axis radius, the least normal float: only a distance of exactly 0 is
// below it (the square root of a sum of squares is never a denormal, and flushing
// denormals to zero cannot change that).
#define KIN_ON_AXIS_MM 1.17549435e-38f


void kin_default_geometry(kin_geometry *geometry)
{
  static const float lengths[4] = {105.0f, 98.0f, 150.0f, 70.0f};  // L1, L2, L3, base_h
  memcpy(geometry, lengths, sizeof(lengths));
  geometry->arm_x = 0.0f;
  geometry->arm_y = 0.0f;
  geometry->arm_yaw = 0.0f;
  float *range = &geometry->base_min;  // base_min, base_max, then joint_min[], joint_max[]
  for (uint8_t k = 0; k < 2 + 2 * KIN_JOINTS; ++k) range[k] = k == 1 || k >= 2 + KIN_JOINTS ? 90.0f : -90.0f;
  geometry->default_pitch = 90.0f;
}

// The words are the wire protocol's error names.
const char *kin_status_name(kin_status status)
{
  switch (status) {
    case KIN_OK: return "ok";
    case KIN_TOO_FAR: return "too_far";
    case KIN_TOO_CLOSE: return "too_close";
    case KIN_BELOW_TABLE: return "below_table";
    case KIN_BASE_RANGE: return "base_range";
    case KIN_JOINT_LIMITS: return "joint_limits";
    case KIN_NOT_CONVERGED: return "not_converged";
    default: return "bad_input";
  }
}

// `a` moved by whole turns into (-half, half]; half is 180 (degrees) or pi (radians).
KIN_NOINLINE float kin_wrap(float a, float half)
{
  while (a > half) a -= 2 * half;
  while (a <= -half) a += 2 * half;
  return a;
}

KIN_NOINLINE float kin_hypot(float a, float b) { return sqrtf(a * a + b * b); }

KIN_NOINLINE float kin_clamp(float value, float low, float high)
{
  return value < low ? low : (value > high ? high : value);
}

// One libm call for the smaller of the two, the larger (at least 0.707) from the root of
// one less its square, where the root is well conditioned: 2.5 libm calls' worth of
// cycles instead of 3.5 on the AVR.
KIN_NOINLINE void kin_sincos(float angle, float *sine, float *cosine)
{
  const float a = kin_wrap(angle, KIN_PI), size = fabsf(a);
  // Outside the middle quarters, the cosine is negative in the far one.
  const bool far = size >= 0.75f * KIN_PI, by_cosine = size > 0.25f * KIN_PI && !far;
  const float first = by_cosine ? cosf(a) : sinf(a), other = sqrtf(1.0f - first * first);
  *(by_cosine ? cosine : sine) = first;
  *(by_cosine ? sine : cosine) = (by_cosine ? a < 0 : far) ? -other : other;
}

// The chain from each joint on to the tip, shared by every forward kinematics and the
// Jacobians: tails[0][k] and tails[1][k] are the reach and height the links k..2 add (each
// link's length x sine and cosine of its absolute angle, from vertical), so the tip is
// (tails[0][0], tails[1][0]) and joint k's column of the Jacobian is (tails[1][k],
// -tails[0][k]). Joints in degrees (`per_unit` KIN_DEG) or radians (1); returns their sum,
// in their unit.
KIN_NOINLINE float kin_chain_tails(const float link[3], const float joint[KIN_JOINTS], float per_unit,
                                   float tails[2][KIN_JOINTS])
{
  float absolute = 0;
  for (uint8_t k = 0; k < KIN_JOINTS; ++k) {
    absolute += joint[k];
    // A link of length 0 (a pinned wrist's) needs no trigonometry.
    float sine = 0, cosine = 0;
    if ((uint8_t)(kin_float_bits(link[k]) >> 24) & 0x7F) kin_sincos(absolute * per_unit, &sine, &cosine);
    tails[0][k] = link[k] * sine;
    tails[1][k] = link[k] * cosine;
  }
  // Summed from the tip back, both rows in one pass over the pair as one array.
  float *term = &tails[0][0];
  for (uint8_t k = 2 * KIN_JOINTS - 1; k-- > 0;)
    if (k != KIN_JOINTS - 1) term[k] += term[k + 1];
  return absolute;
}

// The tip's reach and height; returns the joint sum (deg).
static float kin_planar_tip(const kin_geometry *geometry, const float joint[KIN_JOINTS], float *reach, float *height)
{
  float tails[2][KIN_JOINTS];
  const float sum = kin_chain_tails(&geometry->L1, joint, KIN_DEG, tails);
  *reach = tails[0][0];
  *height = tails[1][0];
  return sum;
}

void kin_planar_fk(const kin_geometry *geometry, const float joint[KIN_JOINTS], float *reach, float *height)
{
  kin_planar_tip(geometry, joint, reach, height);
}

// The world tip of a pose; returns its joint sum (deg).
static inline __attribute__((always_inline)) float kin_world_tip(const kin_geometry *geometry, const kin_pose *pose,
                                                                 float *x, float *y, float *z)
{
  float reach, height;
  const float sum = kin_planar_tip(geometry, pose->joint, &reach, &height);
  float heading = (geometry->arm_yaw + pose->base) * KIN_DEG;
  float sine, cosine;
  kin_sincos(heading, &sine, &cosine);
  *x = geometry->arm_x + reach * cosine;
  *y = geometry->arm_y + reach * sine;
  *z = geometry->base_h + height;
  return sum;
}

void kin_world_fk(const kin_geometry *geometry, const kin_pose *pose, float *x, float *y, float *z)
{
  kin_world_tip(geometry, pose, x, y, z);
}

// A fixed-point build takes the fixed forward kinematics, on the closed form's table
// trigonometry, and so links no float sine.
void kin_tip_of(const kin_geometry *geometry, const kin_pose *pose, kin_tip *tip)
{
  if (KIN_FIXED) return kin_fixed_tip_of(geometry, pose, tip);
  // Within [-180, 180): leaning back over the base, straight down is 90, not -270.
  tip->pitch = kin_pitch_of(kin_world_tip(geometry, pose, &tip->x, &tip->y, &tip->z));
}

void kin_planar_jacobian(const kin_geometry *geometry, const float joint[KIN_JOINTS],
                         float jacobian[2][KIN_JOINTS])
{
  kin_chain_tails(&geometry->L1, joint, KIN_DEG, jacobian);
  for (uint8_t k = 0; k < KIN_JOINTS; ++k) {
    const float reach = jacobian[0][k];
    jacobian[0][k] = jacobian[1][k];  // eq. 41-43
    jacobian[1][k] = -reach;          // eq. 44-46
  }
}

// A key that orders like the float it comes from: range checks become integer compares.
static int32_t kin_order_key(float value)
{
  const int32_t bits = (int32_t)kin_float_bits(value);
  return bits >= 0 ? bits : -(bits & 0x7FFFFFFFL);
}

// The sign bit: -0 counts as negative.
static bool kin_negative(float value)
{
  return (uint8_t)(kin_float_bits(value) >> 24) & 0x80;
}

// `count` floats, each finite and below 2^17 in magnitude (from the exponent bits).
KIN_NOINLINE static bool kin_all_sane(const float *value, uint8_t count)
{
  for (uint8_t k = 0; k < count; ++k)
    if (kin_float_exponent(kin_float_bits(value[k])) >= 127 + 17) return false;
  return true;
}

static bool kin_geometry_sane(const kin_geometry *g)
{
  static_assert(sizeof(kin_geometry) == 16 * sizeof(float), "kin_geometry is all floats");
  if (!kin_all_sane(&g->L1, 16)) return false;
  for (uint8_t k = 0; k < 3; ++k)
    if (kin_order_key((&g->L1)[k]) <= 0) return false;
  if (g->base_max - g->base_min > 360.0f) return false;
  // Each range in order: the base's, then the joints' (within half a turn either way).
  const int32_t half_turn = kin_order_key(180.0f);
  for (uint8_t k = 0; k <= KIN_JOINTS; ++k) {
    const float *range = k ? &g->joint_min[k - 1] : &g->base_min;
    const int32_t low = kin_order_key(range[0]), high = kin_order_key(range[k ? KIN_JOINTS : 1]);
    if (low > high || (k && (low < -half_turn || high > half_turn))) return false;
  }
  return true;
}

float kin_axis_base(const kin_geometry *g, const kin_pose *warm)
{
  return kin_clamp(warm ? warm->base : 0.0f, g->base_min, g->base_max);
}

// Base orientation `turned` for the world `point` (x, y; 0 facing it, 1 half a turn from it
// with the arm leaning back): the base angle, and the signed reach in that plane. Closer to
// the axis than `axis_radius`, the warm base and a reach of 0: every base angle is right
// there, and on the axis itself atan2 of two zeros would hang on their signs. False if the
// base range has no turn of that angle; *base is then the first turn at or above base_min.
static inline __attribute__((always_inline)) bool kin_orient_within(const kin_geometry *g, const float point[2],
                                                                    const kin_pose *warm, uint8_t turned,
                                                                    float axis_radius, float *base, float *reach)
{
  const float dx = point[0] - g->arm_x, dy = point[1] - g->arm_y;
  float heading, along = kin_hypot(dx, dy);
  if (along < axis_radius) {
    heading = kin_axis_base(g, warm);
    along = 0;
  } else {
    heading = atan2f(dy, dx) * (1.0f / KIN_DEG) - g->arm_yaw;
  }
  if (turned) {
    heading += 180.0f;
    along = -along;
  }
  *reach = along;
  // Whole turns off until at or below base_max, then on until at or above base_min: an
  // angle already in range stays exactly as it is.
  const float low = g->base_min - KIN_RANGE_SLACK_DEG, high = g->base_max + KIN_RANGE_SLACK_DEG;
  while (heading > high) heading -= 360.0f;
  while (heading < low) heading += 360.0f;
  *base = heading;
  return heading <= high;
}

// The closed form's orientation: closer than KIN_AXIS_RADIUS_MM the target counts as on the
// axis.
KIN_NOINLINE bool kin_orient(const kin_geometry *g, const float point[2], const kin_pose *warm,
                                    uint8_t turned, float *base, float *reach)
{
  return kin_orient_within(g, point, warm, turned, KIN_AXIS_RADIUS_MM, base, reach);
}

kin_status kin_base_angle(const kin_geometry *geometry, float x, float y, float *base_deg, float *reach)
{
  *base_deg = 0.0f;
  *reach = 0.0f;
  const float point[2] = {x, y};
  if (!kin_geometry_sane(geometry) || !kin_all_sane(point, 2)) return KIN_BAD_INPUT;
  if (kin_orient(geometry, point, 0, 0, base_deg, reach) || kin_orient(geometry, point, 0, 1, base_deg, reach))
    return KIN_OK;
  kin_orient(geometry, point, 0, 0, base_deg, reach);  // the facing angle it would have needed
  return KIN_BASE_RANGE;
}

// Validation (KIN_BAD_INPUT), then the table.
KIN_NOINLINE kin_status kin_check(const kin_geometry *g, const kin_target *target, const kin_pose *warm)
{
  if (!g || !target || !kin_geometry_sane(g) || !kin_all_sane(&target->x, target->has_pitch ? 4 : 3))
    return KIN_BAD_INPUT;
  if (warm && !kin_all_sane(&warm->base, 1 + KIN_JOINTS)) return KIN_BAD_INPUT;
  if (kin_order_key(target->z) < 0) return KIN_BELOW_TABLE;
  return KIN_OK;
}

typedef kin_planar<kin_math_float> kin_float_planar;

// The chain's lengths, and its limits in radians.
static void kin_model_of(const kin_geometry *g, kin_math_float::Model *m)
{
  memcpy(m->link, &g->L1, sizeof(m->link));
  for (uint8_t j = 0; j < KIN_JOINTS; ++j) {
    m->lower[j] = g->joint_min[j] * KIN_DEG;
    m->upper[j] = g->joint_max[j] * KIN_DEG;
  }
}

// j1 + j2 + j3 wanted (rad): the requested pitch, or the default one, + 90 deg.
static float kin_goal_sum(const kin_geometry *g, const kin_target *target)
{
  return ((target->has_pitch ? target->pitch : g->default_pitch) + 90.0f) * KIN_DEG;
}

// The result's joints scaled by `scale` to degrees, and the pitch they give.
static inline __attribute__((always_inline)) void kin_set_pose(kin_result *result, float scale)
{
  // Within one turn, [-180, 180): leaning back over the base, straight down is 90, not -270.
  float down = 90.0f;
  for (uint8_t j = 0; j < KIN_JOINTS; ++j) down -= result->pose.joint[j] *= scale;
  result->pitch = -kin_wrap(down, 180.0f);
}

KIN_NOT_SPECIALISED kin_status kin_solve(const kin_geometry *geometry, const kin_target *target, const kin_pose *warm,
                     kin_result *result)
{
  memset(result, 0, sizeof(*result));
  kin_status status = kin_check(geometry, target, warm);
  if (status == KIN_OK) {
    kin_math_float::Model model;
    kin_model_of(geometry, &model);
    kin_float_planar::problem problem;
    memset(&problem, 0, sizeof(problem));
    problem.model = &model;
    problem.height = target->z - geometry->base_h;
    problem.goal_sum = kin_goal_sum(geometry, target);
    problem.has_pitch = target->has_pitch ? 1 : 0;
    if (warm) problem.warm_elbow = kin_negative(warm->joint[1]) ? -1 : 1;
    status = KIN_BASE_RANGE;
    float reach = 0;
    for (uint8_t turned = 0; turned < 2; ++turned) {  // facing the target, then leaning back
      // Solved straight into the result (on a failure its pose means nothing).
      if (!kin_orient(geometry, &target->x, warm, turned, &result->pose.base, &reach)) continue;
      problem.reach = reach;
      if (kin_float_planar::solve(&problem, result->pose.joint)) {
        kin_set_pose(result, 1.0f / KIN_DEG);
        // The closed form's tip is the target itself (up to rounding, and to a joint clamped
        // a rounding onto its limit: under 0.02 mm); over the axis it is the axis point.
        memcpy(&result->x, &target->x, 3 * sizeof(float));
        if (reach == 0) {
          result->x = geometry->arm_x;
          result->y = geometry->arm_y;
          result->residual = kin_hypot(target->x - geometry->arm_x, target->y - geometry->arm_y);
        }
        return result->status = KIN_OK;
      }
      // The failure is told for the first orientation the base allows.
      if (status == KIN_BASE_RANGE) status = kin_float_planar::classify(&problem, problem.has_pitch);
    }
    // Neither way allowed: beyond the chain's length is still told first.
    problem.reach = reach;  // the reach kin_orient found, though no base angle fits it
    if (status == KIN_BASE_RANGE && kin_float_planar::classify(&problem, false) == KIN_TOO_FAR)
      status = KIN_TOO_FAR;
  }
  result->status = status;
  return status;
}

// The closed form's reason why (reach, height) has no pose, the pitch left free.
static kin_status kin_classify_free(const kin_math_float::Model *m, float reach, float height)
{
  kin_float_planar::problem problem;
  memset(&problem, 0, sizeof(problem));
  problem.model = m;
  problem.reach = reach;
  problem.height = height;
  return kin_float_planar::classify(&problem, false);
}

KIN_NOINLINE float kin_dot(const float u[], uint8_t stride, const float v[], uint8_t count)
{
  float sum = 0;
  for (uint8_t k = 0; k < count; ++k, u += stride) sum += *u * v[k];
  return sum;
}

// joint += J^T (J J^T + damping I)^-1 e (deg) for a 2x3 planar Jacobian J (per radian; a
// zeroed column steps 0): the damped pseudo-inverse, which stays bounded near
// singularities, each joint's change clamped (the model is linear only nearby). The
// symmetric 2x2 (a00, a01, a11) is inverted by its adjugate: laid out as (a11, -a01, a00,
// a01), its rows (a11, -a01) and (-a01, a00) and the determinant a11 a00 - a01 a01 are
// each one dot product of neighbours. Out of line: its frame is off kin_planar_newton's.
KIN_NOINLINE void kin_damped_step(const float jacobian[2][KIN_JOINTS], const float error[2], float damping,
                                  float joint[KIN_JOINTS])
{
  float adjugate[4], y[2];
  for (uint8_t k = 0; k < 3; ++k)  // a00, a01, a11 into places 2, 3, 0
    adjugate[(k + 2) & 3] = kin_dot(jacobian[k >> 1], 1, jacobian[(k + 1) >> 1], KIN_JOINTS);
  adjugate[1] = -adjugate[3];
  for (uint8_t k = 0; k < 4; k += 2) adjugate[k] += damping;
  const float per_det = (1.0f / KIN_DEG) / kin_dot(adjugate, 1, &adjugate[2], 2);
  for (uint8_t r = 0; r < 2; ++r) y[r] = kin_dot(&adjugate[r], 1, error, 2) * per_det;
  for (uint8_t j = 0; j < KIN_JOINTS; ++j)
    joint[j] += kin_clamp(kin_dot(&jacobian[0][j], KIN_JOINTS, y, 2), -KIN_MAX_STEP_DEG, KIN_MAX_STEP_DEG);
}

// Here, beside kin_solve_dls, under this file's optimisation settings.
KIN_NOINLINE kin_status kin_planar_newton(const kin_geometry *g, const kin_planar_aim *aim, float joint[KIN_JOINTS],
                                          uint8_t *iterations)
{
  return kin_float_jacobian::newton(g, aim, joint, nullptr, iterations);
}

kin_status kin_solve_dls(const kin_geometry *geometry, const kin_target *target, const kin_pose *start,
                         uint8_t max_iterations, kin_result *result)
{
  memset(result, 0, sizeof(*result));
  kin_status status = kin_check(geometry, target, start);
  const kin_geometry *g = geometry;
  kin_math_float::Model model;
  kin_model_of(g, &model);
  const float height = target->z - g->base_h;
  float base = 0, reach = 0;
  if (status == KIN_OK) {
    // The true target, however near the axis: aimed at the axis point instead, from the
    // straight arm the error is purely vertical and that singular pose steps nowhere.
    bool fits = false;
    for (uint8_t turned = 0; turned < 2 && !fits; ++turned)
      fits = kin_orient_within(g, &target->x, start, turned, KIN_ON_AXIS_MM, &base, &reach);
    if (!fits) status = kin_classify_free(&model, reach, height) == KIN_TOO_FAR ? KIN_TOO_FAR : KIN_BASE_RANGE;
  }
  if (status != KIN_OK) {
    result->status = status;
    return status;
  }
  kin_planar_aim aim;
  aim.goal[0] = reach;
  aim.goal[1] = height;
  memcpy(aim.chain.link, &g->L1, sizeof(aim.chain.link));
  const float damping = KIN_DAMPING_FRACTION * (g->L1 + g->L2 + g->L3);
  aim.chain.damping = damping * damping;
  aim.pinned = false;
  aim.sum = 0;
  aim.cap = max_iterations;
  aim.tolerance = KIN_DLS_TOLERANCE_MM * KIN_DLS_TOLERANCE_MM;
  aim.strict = false;
  float *joint = result->pose.joint;
  for (uint8_t j = 0; j < KIN_JOINTS; ++j) joint[j] = kin_wrap(start ? start->joint[j] : 0.0f, 180.0f);
  if (kin_planar_newton(g, &aim, joint, &result->iterations) == KIN_OK) {
    result->pose.base = base;
    kin_set_pose(result, 1.0f);
    kin_world_fk(g, &result->pose, &result->x, &result->y, &result->z);
    result->residual = kin_hypot(kin_hypot(result->x - target->x, result->y - target->y), result->z - target->z);
    result->status = result->residual <= KIN_ACCEPT_MM ? KIN_OK : KIN_NOT_CONVERGED;
    return result->status;
  }
  memset(&result->pose, 0, sizeof(result->pose));
  // One local search proves nothing about the joint limits: only the workspace bounds are certain.
  status = kin_classify_free(&model, reach, height);
  if (status == KIN_JOINT_LIMITS) status = KIN_NOT_CONVERGED;
  result->status = status;
  return status;
}
