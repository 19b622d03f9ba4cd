// HuePick kinematics: conventions, forward kinematics, base angle, and the float solver.
#include "kinematics.h"

#include <math.h>
#include <string.h>

#include "kin_internal.h"
#include "kin_math_float.h"
#include "kin_trig.h"

#define KIN_RANGE_SLACK_DEG 1e-3f
#define KIN_REACH_SLACK_MM 1e-3f

void kin_default_geometry(kin_geometry *geometry)
{
  geometry->L1 = 105.0f;
  geometry->L2 = 98.0f;
  geometry->L3 = 150.0f;
  geometry->base_h = 70.0f;
  geometry->arm_x = 0.0f;
  geometry->arm_y = 0.0f;
  geometry->arm_yaw = 0.0f;
  geometry->base_min = -90.0f;
  geometry->base_max = 90.0f;
  for (uint8_t j = 0; j < KIN_JOINTS; ++j) {
    geometry->joint_min[j] = -90.0f;
    geometry->joint_max[j] = 90.0f;
  }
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

static float kin_radians(float degrees) { return degrees * KIN_DEG_TO_RAD; }

// Shared by FK and Jacobian: the link vectors' sines and cosines with libm (reference accuracy).
static void kin_link_terms(const kin_geometry *g, const float joint[KIN_JOINTS], float along_sin[3],
                           float along_cos[3])
{
  const float link[3] = {g->L1, g->L2, g->L3};
  float absolute = 0;
  for (uint8_t k = 0; k < 3; ++k) {
    absolute += kin_radians(joint[k]);
    along_sin[k] = link[k] * sinf(absolute);
    along_cos[k] = link[k] * cosf(absolute);
  }
}

void kin_planar_fk(const kin_geometry *geometry, const float joint[KIN_JOINTS], float *reach, float *height)
{
  float along_sin[3], along_cos[3];
  kin_link_terms(geometry, joint, along_sin, along_cos);
  *reach = along_sin[0] + along_sin[1] + along_sin[2];
  *height = along_cos[0] + along_cos[1] + along_cos[2];
}

void kin_world_fk(const kin_geometry *geometry, const kin_pose *pose, float *x, float *y, float *z)
{
  float reach, height;
  kin_planar_fk(geometry, pose->joint, &reach, &height);
  float heading = kin_radians(geometry->arm_yaw + pose->base);
  *x = geometry->arm_x + reach * cosf(heading);
  *y = geometry->arm_y + reach * sinf(heading);
  *z = geometry->base_h + height;
}

void kin_planar_jacobian(const kin_geometry *geometry, const float joint[KIN_JOINTS],
                         float jacobian[2][KIN_JOINTS])
{
  float along_sin[3], along_cos[3];
  kin_link_terms(geometry, joint, along_sin, along_cos);
  float tail_sin = 0, tail_cos = 0;
  for (int8_t k = 2; k >= 0; --k) {
    tail_sin += along_sin[k];
    tail_cos += along_cos[k];
    jacobian[0][k] = tail_cos;   // eq. 41-43
    jacobian[1][k] = -tail_sin;  // eq. 44-46
  }
}

// Finite and below 2^17 in magnitude, from the exponent bits: a float compare costs
// ~60 cycles on the AVR and a solve checks some twenty values.
static bool kin_sane(float value)
{
  uint32_t bits;
  memcpy(&bits, &value, sizeof(bits));
  return kin_float_exponent(bits) < 127 + 17;
}

static float kin_wrap_degrees(float degrees)
{
  while (degrees > 180.0f) degrees -= 360.0f;
  while (degrees <= -180.0f) degrees += 360.0f;
  return degrees;
}

// The base servo angle equal to `heading` (in (-180, 180]) modulo a turn, if one is
// within range: the range spans at most a turn, so one shift by a turn is enough.
static bool kin_fit_base_range(const kin_geometry *g, float heading, float *base)
{
  float low = g->base_min - KIN_RANGE_SLACK_DEG, high = g->base_max + KIN_RANGE_SLACK_DEG;
  if (heading < low) heading += 360.0f;
  else if (heading > high) heading -= 360.0f;
  if (heading < low || heading > high) return false;
  *base = heading;
  return true;
}

static float kin_clamp_base(const kin_geometry *g, float base)
{
  float fitted;
  if (kin_fit_base_range(g, base, &fitted)) return fitted;
  float to_min = fabsf(kin_wrap_degrees(base - g->base_min));
  float to_max = fabsf(kin_wrap_degrees(base - g->base_max));
  return to_min < to_max ? g->base_min : g->base_max;
}

// A key that orders like the float it comes from, so that range checks are integer
// compares (float compares cost ~80 cycles each on the AVR).
static int32_t kin_order_key(float value)
{
  int32_t bits;
  memcpy(&bits, &value, sizeof(bits));
  return bits >= 0 ? bits : -(bits & 0x7FFFFFFFL);
}

static bool kin_geometry_sane(const kin_geometry *g)
{
  static_assert(sizeof(kin_geometry) == 16 * sizeof(float), "kin_geometry is all floats");
  const float *field = &g->L1;
  for (uint8_t k = 0; k < sizeof(kin_geometry) / sizeof(float); ++k)
    if (!kin_sane(field[k])) return false;
  if (kin_order_key(g->L1) <= 0 || kin_order_key(g->L2) <= 0 || kin_order_key(g->L3) <= 0) return false;
  if (kin_order_key(g->base_min) > kin_order_key(g->base_max) || g->base_max - g->base_min > 360.0f) return false;
  const int32_t half_turn = kin_order_key(180.0f), minus_half_turn = kin_order_key(-180.0f);
  for (uint8_t j = 0; j < KIN_JOINTS; ++j) {
    int32_t low = kin_order_key(g->joint_min[j]), high = kin_order_key(g->joint_max[j]);
    if (low > high || low < minus_half_turn || high > half_turn) return false;
  }
  return true;
}

// Fills up to two orientations; the first faces the target (or is kept, on the axis).
static kin_status kin_orient(const kin_geometry *g, float x, float y, const kin_pose *warm,
                             kin_orientation orientation[2], uint8_t *count)
{
  *count = 0;
  float dx = x - g->arm_x, dy = y - g->arm_y;
  float reach = sqrtf(dx * dx + dy * dy);
  if (reach < KIN_AXIS_RADIUS_MM) {
    // Straight above or below the axis every base angle is right: do not turn, and reach
    // along the kept heading (the miss across it is below KIN_AXIS_RADIUS_MM).
    float base = kin_axis_base(g, warm);
    float s, c;
    kin_trig_fast_sincos(kin_radians(g->arm_yaw + base), &s, &c);
    orientation[0].base = base;
    orientation[0].reach = dx * c + dy * s;
    orientation[0].toward_x = c;
    orientation[0].toward_y = s;
    *count = 1;
    return KIN_OK;
  }
  // Integer atan2 on 1/64 mm: exact signs in all four quadrants, no libm.
  int32_t angle = kin_trig_atan2((int32_t)(dy * 64.0f), (int32_t)(dx * 64.0f));
  float facing = kin_wrap_degrees((float)angle * (1.0f / KIN_TRIG_UNITS_PER_DEGREE) - g->arm_yaw);
  // Facing the target, then turned half a turn with the arm leaning back.
  float heading = facing, sign = 1.0f / reach;
  for (uint8_t turned = 0; turned < 2; ++turned) {
    kin_orientation *o = &orientation[*count];
    if (kin_fit_base_range(g, heading, &o->base)) {
      o->reach = reach * sign * reach;
      o->toward_x = dx * sign;
      o->toward_y = dy * sign;
      ++*count;
    }
    heading = kin_wrap_degrees(heading + 180.0f);
    sign = -sign;
  }
  if (*count == 0) {
    orientation[0].base = facing;
    orientation[0].reach = reach;
    return KIN_BASE_RANGE;
  }
  return KIN_OK;
}

kin_status kin_base_angle(const kin_geometry *geometry, float x, float y, float *base_deg, float *reach)
{
  *base_deg = 0.0f;
  *reach = 0.0f;
  if (!kin_geometry_sane(geometry) || !kin_sane(x) || !kin_sane(y)) return KIN_BAD_INPUT;
  kin_orientation orientation[2];
  uint8_t count;
  kin_status status = kin_orient(geometry, x, y, 0, orientation, &count);
  *base_deg = orientation[0].base;
  *reach = orientation[0].reach;
  return status;
}

static bool kin_pose_sane(const kin_pose *pose)
{
  if (!kin_sane(pose->base)) return false;
  for (uint8_t j = 0; j < KIN_JOINTS; ++j)
    if (!kin_sane(pose->joint[j])) return false;
  return true;
}

KIN_NOINLINE kin_status kin_check_input(const kin_geometry *geometry, const kin_target *target, const kin_pose *warm)
{
  if (!geometry || !target || !kin_geometry_sane(geometry)) return KIN_BAD_INPUT;
  if (!kin_sane(target->x) || !kin_sane(target->y) || !kin_sane(target->z)) return KIN_BAD_INPUT;
  if (target->has_pitch && !kin_sane(target->pitch)) return KIN_BAD_INPUT;
  if (warm && !kin_pose_sane(warm)) return KIN_BAD_INPUT;
  if (kin_order_key(target->z) < 0) return KIN_BELOW_TABLE;
  return KIN_OK;
}

KIN_NOINLINE float kin_axis_base(const kin_geometry *geometry, const kin_pose *warm)
{
  return kin_clamp_base(geometry, warm ? warm->base : 0.0f);
}

kin_status kin_prepare(const kin_geometry *geometry, const kin_target *target, const kin_pose *warm,
                       kin_orientation orientation[2], uint8_t *count)
{
  *count = 0;
  kin_status status = kin_check_input(geometry, target, warm);
  if (status != KIN_OK) return status;
  float dx = target->x - geometry->arm_x, dy = target->y - geometry->arm_y;
  float height = target->z - geometry->base_h;
  float total = geometry->L1 + geometry->L2 + geometry->L3;
  if (dx * dx + dy * dy + height * height > (total + KIN_REACH_SLACK_MM) * (total + KIN_REACH_SLACK_MM))
    return KIN_TOO_FAR;
  return kin_orient(geometry, target->x, target->y, warm, orientation, count);
}

float kin_goal_pitch(const kin_geometry *geometry, const kin_target *target)
{
  return target->has_pitch ? target->pitch : geometry->default_pitch;
}

static float kin_clamp(float value, float low, float high)
{
  return value < low ? low : (value > high ? high : value);
}

// Planar FK with the table sine: the solvers' own view, without pulling libm sin/cos
// into a firmware that links only them.
static void kin_fast_planar_fk(const kin_geometry *g, const float joint_deg[KIN_JOINTS], float *reach, float *height)
{
  const float link[3] = {g->L1, g->L2, g->L3};
  float absolute = 0;
  *reach = 0;
  *height = 0;
  for (uint8_t j = 0; j < KIN_JOINTS; ++j) {
    absolute += joint_deg[j];
    float s, c;
    kin_trig_fast_sincos(kin_radians(absolute), &s, &c);
    *reach += link[j] * s;
    *height += link[j] * c;
  }
}

static float kin_shoulder_distance(const kin_geometry *g, float elbow, float wrist)
{
  const float joint[KIN_JOINTS] = {0.0f, elbow, wrist};
  float reach, height;
  kin_fast_planar_fk(g, joint, &reach, &height);
  return sqrtf(reach * reach + height * height);
}

// Farthest the tip gets from the shoulder: the two outer joints as straight as allowed.
static float kin_outer_radius(const kin_geometry *g)
{
  return kin_shoulder_distance(g, kin_clamp(0.0f, g->joint_min[1], g->joint_max[1]),
                               kin_clamp(0.0f, g->joint_min[2], g->joint_max[2]));
}

// Nearest the tip gets to the shoulder, taken at the corners of the elbow and wrist
// ranges: exact for ranges like the default +-90 deg, where folding both joints as far
// as allowed the same way is the tightest the chain gets.
static float kin_inner_radius(const kin_geometry *g)
{
  float nearest = g->L1 + g->L2 + g->L3;
  for (uint8_t corner = 0; corner < 4; ++corner) {
    float distance = kin_shoulder_distance(g, corner & 1 ? g->joint_max[1] : g->joint_min[1],
                                           corner & 2 ? g->joint_max[2] : g->joint_min[2]);
    if (distance < nearest) nearest = distance;
  }
  return nearest;
}

kin_status kin_classify_failure(const kin_geometry *geometry, const kin_target *target, float reach,
                                uint8_t came_close)
{
  float height = target->z - geometry->base_h;
  if (target->has_pitch) {
    float s, c;
    kin_trig_fast_sincos(kin_radians(target->pitch + 90.0f), &s, &c);
    float wx = reach - geometry->L3 * s, wy = height - geometry->L3 * c;
    float wrist = sqrtf(wx * wx + wy * wy);
    if (wrist > geometry->L1 + geometry->L2) return KIN_TOO_FAR;
    if (wrist < fabsf(geometry->L1 - geometry->L2)) return KIN_TOO_CLOSE;
  }
  float distance = sqrtf(reach * reach + height * height);
  if (distance > kin_outer_radius(geometry) + KIN_REACH_SLACK_MM) return KIN_TOO_FAR;
  if (distance < kin_inner_radius(geometry) - KIN_REACH_SLACK_MM) return KIN_TOO_CLOSE;
  return came_close ? KIN_NOT_CONVERGED : KIN_JOINT_LIMITS;
}

kin_status kin_finish(const kin_geometry *geometry, const kin_target *target, const kin_orientation *orientation,
                      const float joint_deg[KIN_JOINTS], float reach, float height, uint8_t iterations,
                      kin_result *result)
{
  result->pose.base = orientation->base;
  for (uint8_t j = 0; j < KIN_JOINTS; ++j) result->pose.joint[j] = joint_deg[j];
  // Within one turn, [-180, 180): leaning back over the base, straight down is 90, not -270.
  float pitch = joint_deg[0] + joint_deg[1] + joint_deg[2] - 90.0f;
  result->pitch = pitch - 360.0f * floorf((pitch + 180.0f) / 360.0f);
  result->x = geometry->arm_x + reach * orientation->toward_x;
  result->y = geometry->arm_y + reach * orientation->toward_y;
  result->z = geometry->base_h + height;
  float ex = result->x - target->x, ey = result->y - target->y, ez = result->z - target->z;
  result->residual = sqrtf(ex * ex + ey * ey + ez * ez);
  result->iterations = iterations;
  result->status = result->residual <= KIN_ACCEPT_MM ? KIN_OK : KIN_NOT_CONVERGED;
  return result->status;
}

kin_status kin_solve(const kin_geometry *geometry, const kin_target *target, const kin_pose *warm,
                     kin_result *result)
{
  return kin_solve_with<kin_math_float>(geometry, target, warm, result);
}

kin_status kin_solve_dls(const kin_geometry *geometry, const kin_target *target, const kin_pose *start,
                         uint8_t max_iterations, kin_result *result)
{
  typedef kin_math_float M;
  memset(result, 0, sizeof(*result));
  kin_orientation orientation[2];
  uint8_t count = 0;
  kin_status status = kin_prepare(geometry, target, start, orientation, &count);
  M::Model model;
  M::init(&model, geometry);
  if (status != KIN_OK) {
    result->status = status;
    return status;
  }
  kin_planar<M>::problem problem;
  kin_make_problem<M>(&model, geometry, target, start, orientation[0].reach, &problem);
  float begin[KIN_JOINTS] = {0.0f, 0.0f, 0.0f};
  if (start)
    for (uint8_t j = 0; j < KIN_JOINTS; ++j) begin[j] = M::angle_from_degrees(start->joint[j]);
  float joint[KIN_JOINTS];
  if (kin_planar<M>::solve_dls_only(&problem, begin, max_iterations, joint))
    return kin_report<M>(&problem, geometry, target, &orientation[0], joint, problem.iterations, result);
  result->iterations = problem.iterations;
  // One local search proves nothing about the joint limits: only the workspace bounds are certain.
  status = kin_classify_failure(geometry, target, orientation[0].reach, problem.came_close);
  result->status = status == KIN_JOINT_LIMITS ? KIN_NOT_CONVERGED : status;
  return result->status;
}
