// The Jacobian solvers in float: the paper's pseudo-inverse iteration as a point-to-point
// solver (kin_solve_with), and the Cartesian line step (kin_line_step) with its whole-path
// check (kin_check_line).
//
// Rotated into the arm's plane, the 3x4 Jacobian of (x, y, z, pitch) by (base, shoulder,
// elbow, wrist) splits into the base alone (the tangential direction, which atan2 of the
// target meets exactly) and the planar block. A required pitch fixes the wrist point, so
// the planar block is the damped pseudo-inverse of the 2x2 Jacobian of the wrist point by
// shoulder and elbow, the wrist taking the rest of the joint sum; with the pitch free it is
// the paper's 2x3 one of the tip. Both are kin_planar_newton's damped 2-row solve.
//
// On the AVR every float operation is a call with its operands loaded and stored around
// it, so the code is written as kinematics.cpp is: loops, one routine for each thing.
#ifdef __AVR__
#pragma GCC optimize("no-move-loop-invariants,no-tree-sink,no-tree-loop-optimize")
#endif

#include <math.h>
#include <string.h>

#include "kinematics.h"
#include "kin_internal.h"

#ifndef KIN_JACOBIAN_ITERATIONS
#define KIN_JACOBIAN_ITERATIONS 32       // the point solver's cap, per start
#endif
#ifndef KIN_JACOBIAN_TOLERANCE_MM
#define KIN_JACOBIAN_TOLERANCE_MM 0.02f  // the point solver converges this close to the target
#endif
#ifndef KIN_JACOBIAN_DAMPING_MM
#define KIN_JACOBIAN_DAMPING_MM 1.0f     // lambda: below this singular value a direction is damped
#endif
#ifndef KIN_JACOBIAN_MAX_BASE_STEP_DEG
#define KIN_JACOBIAN_MAX_BASE_STEP_DEG 20.0f  // a line frame turns the base at most this far
#endif
#ifndef KIN_LINE_END_MM
#define KIN_LINE_END_MM 0.002f           // the frame that reaches the goal ends this close to it
#endif
#ifndef KIN_LINE_REFINEMENTS
#define KIN_LINE_REFINEMENTS 6           // Newton steps per frame: a frame's step is small, two or three suffice
#endif
#ifndef KIN_CHECK_LINE_SAMPLES
#define KIN_CHECK_LINE_SAMPLES 200       // most points kin_check_line solves
#endif
#define KIN_COLD_SEEDS 3                 // cold starts, each leaning forward and back


// delta = to - from over a tip's four fields, the pitch's the short way round; returns
// the distance in mm.
KIN_NOINLINE static float kin_tip_delta(const float from[4], const float to[4], float delta[4])
{
  for (uint8_t k = 0; k < 4; ++k) delta[k] = to[k] - from[k];
  delta[3] = kin_wrap(delta[3], 180.0f);
  return kin_hypot(kin_hypot(delta[0], delta[1]), delta[2]);
}

// From `pose` toward the world tip `aim` (mm, pitch deg; `pitch_free`: the position alone,
// the paper's iteration, so the pitch moves as little as the position lets it): the base
// by atan2, facing the aim or leaning back, whichever turns it less (a strict solve: at
// most KIN_JACOBIAN_MAX_BASE_STEP_DEG, else KIN_BASE_RANGE), the planar chain by
// kin_planar_newton. `pose` ends at the last pose tried.
KIN_NOINLINE static kin_status kin_newton_to(const kin_geometry *g, const float aim[4], bool pitch_free, uint8_t cap,
                                             float tolerance, bool strict, kin_pose *pose, uint8_t *iterations)
{
  float turn = strict ? KIN_JACOBIAN_MAX_BASE_STEP_DEG : 1e9f, base = 0;
  bool found = false;
  kin_planar_aim planar;
  // The two orientations are half a turn apart: one within a quarter turn is the nearer.
  for (uint8_t turned = 0; turned < 2 && !(found && turn <= 90.0f); ++turned) {
    float heading, reach;
    if (kin_orient(g, aim, pose, turned, &heading, &reach) && fabsf(heading - pose->base) <= turn) {
      turn = fabsf(heading - pose->base);
      base = heading;
      planar.goal[0] = reach;
      found = true;
    }
  }
  *iterations = 0;
  if (!found) return KIN_BASE_RANGE;
  planar.goal[1] = aim[2] - g->base_h;
  memcpy(planar.link, &g->L1, sizeof(planar.link));
  planar.sum = aim[3] + 90.0f;
  if (!pitch_free) {
    float sine, cosine;
    kin_sincos(planar.sum * KIN_DEG, &sine, &cosine);
    planar.goal[0] -= g->L3 * sine;
    planar.goal[1] -= g->L3 * cosine;
    planar.link[2] = 0;
  }
  planar.pinned = !pitch_free;
  planar.damping = KIN_JACOBIAN_DAMPING_MM * KIN_JACOBIAN_DAMPING_MM;
  planar.cap = cap;
  planar.tolerance = tolerance;
  planar.strict = strict;
  pose->base = base;
  return kin_planar_newton(g, &planar, pose->joint, iterations);
}

// Above zero and finite, from the bits (integer compares, no float calls).
static bool kin_positive_finite(float value)
{
  const uint32_t bits = kin_float_bits(value);
  return (int32_t)bits > 0 && kin_float_exponent(bits) != 255;
}

static void kin_target_of(const float tip[4], kin_target *target)
{
  memcpy(&target->x, tip, 4 * sizeof(float));
  target->has_pitch = 1;
}

// Why an iteration that failed with `status` found no pose: a local iteration proves
// nothing about reachability, so the closed form tells (KIN_OK from it: `status` stands).
// Out of line: its result is off the callers' stacks.
KIN_NOINLINE static kin_status kin_why_not(const kin_geometry *g, const kin_target *target, const kin_pose *warm,
                                           kin_status status)
{
  kin_result closed;
  const kin_status reachable = kin_closed_solve(g, target, warm, &closed);
  return reachable != KIN_OK ? reachable : status;
}

static kin_status kin_solve_jacobian(const kin_geometry *g, const kin_target *target, const kin_pose *warm,
                                     kin_result *result)
{
  memset(result, 0, sizeof(*result));
  kin_status status = kin_check(g, target, warm);
  if (status == KIN_OK) {
    // From the warm pose; cold, from elbows bent 90, 60 and 30 deg, leaning forward and
    // then back (the straight arm is singular): the first that converges.
    const float aim[4] = {target->x, target->y, target->z, target->has_pitch ? target->pitch : 0.0f};
    for (uint8_t attempt = 0; attempt < 2 * KIN_COLD_SEEDS; ++attempt) {
      kin_pose *pose = &result->pose;
      if (warm) {
        *pose = *warm;
      } else {
        pose->base = 0;
        for (uint8_t j = 0; j < KIN_JOINTS; ++j) {
          const int8_t bend = (int8_t)(j == 2 ? 90 : (j ? 90 - 30 * (attempt >> 1) : 30 * (attempt >> 1)));
          pose->joint[j] = attempt & 1 ? -bend : bend;
        }
      }
      uint8_t used;
      status = kin_newton_to(g, aim, !target->has_pitch, KIN_JACOBIAN_ITERATIONS, KIN_JACOBIAN_TOLERANCE_MM, false,
                             pose, &used);
      result->iterations = (uint8_t)(result->iterations + used);
      if (status == KIN_OK || warm) break;
    }
    if (status == KIN_OK) {
      kin_tip tip;
      kin_tip_of(g, &result->pose, &tip);
      memcpy(&result->x, &tip.x, 3 * sizeof(float));
      result->pitch = tip.pitch;
      float delta[4];
      result->residual = kin_tip_delta(&tip.x, &target->x, delta);
      return result->status = KIN_OK;
    }
    status = kin_why_not(g, target, warm, KIN_NOT_CONVERGED);
    memset(&result->pose, 0, sizeof(result->pose));
  }
  return result->status = status;
}

kin_status kin_solve_with(kin_solver solver, const kin_geometry *geometry, const kin_target *target,
                          const kin_pose *warm, kin_result *result)
{
  if (solver == KIN_SOLVER_JACOBIAN) return kin_solve_jacobian(geometry, target, warm, result);
  return kin_closed_solve(geometry, target, warm, result);
}

kin_status kin_line_step(const kin_geometry *geometry, const kin_pose *now, const kin_tip *goal, float max_mm,
                         float max_pitch_deg, kin_pose *next)
{
  if (!now || !next || !goal) return KIN_BAD_INPUT;
  *next = *now;
  kin_target target;
  kin_target_of(&goal->x, &target);
  kin_status status = kin_check(geometry, &target, now);
  if (status != KIN_OK) return status;
  if (!kin_positive_finite(max_mm) || !kin_positive_finite(max_pitch_deg)) return KIN_BAD_INPUT;
  // The frame's point on the line (into `target`): as far as both limits allow.
  kin_tip tip;
  kin_tip_of(geometry, now, &tip);
  float delta[4];
  const float distance = kin_tip_delta(&tip.x, &goal->x, delta);
  float fraction = 1.0f;
  bool last = true;  // the frame that reaches the goal ends on it
  for (uint8_t k = 0; k < 2; ++k) {
    const float size = k ? fabsf(delta[3]) : distance, limit = k ? max_pitch_deg : max_mm;
    if (size * fraction > limit) {
      fraction = limit / size;
      last = false;
    }
  }
  float *point = &target.x;
  if (!last)
    for (uint8_t k = 0; k < 4; ++k) point[k] = (&tip.x)[k] + delta[k] * fraction;
  uint8_t iterations;
  status = kin_newton_to(geometry, point, false, KIN_LINE_REFINEMENTS, last ? KIN_LINE_END_MM : KIN_LINE_TOLERANCE_MM,
                         true, next, &iterations);
  if (status == KIN_OK) return KIN_OK;
  *next = *now;
  // Off the line: whether the point is reachable at all.
  return kin_why_not(geometry, &target, now, status);
}

kin_status kin_check_line(const kin_geometry *geometry, const kin_tip *from, const kin_tip *to, float step_mm)
{
  if (!from || !to || !kin_positive_finite(step_mm)) return KIN_BAD_INPUT;
  kin_target target;
  kin_status status;
  for (uint8_t end = 0; end < 2; ++end) {
    kin_target_of(end ? &to->x : &from->x, &target);
    if ((status = kin_check(geometry, &target, 0)) != KIN_OK) return status;
  }
  float delta[4];
  const float samples = ceilf(kin_tip_delta(&from->x, &to->x, delta) / step_mm);
  if (samples > KIN_CHECK_LINE_SAMPLES) return KIN_BAD_INPUT;
  const uint8_t count = (uint8_t)samples;
  kin_result result;
  kin_pose previous;
  for (uint8_t k = 0; k <= count; ++k) {
    const float along = count ? (float)k / count : 0.0f;
    for (uint8_t f = 0; f < 4; ++f) (&target.x)[f] = (&from->x)[f] + delta[f] * along;
    // Warm from the previous point: the elbow side the line keeps.
    status = kin_closed_solve(geometry, &target, k ? &previous : 0, &result);
    if (status != KIN_OK) return status;
    // A line is followed continuously: the elbow cannot change sides on the way, nor the
    // base turn over to lean back.
    if (k && (result.pose.joint[1] < 0) != (previous.joint[1] < 0) && fabsf(result.pose.joint[1]) > 1.0f)
      return KIN_JOINT_LIMITS;
    if (k && fabsf(result.pose.base - previous.base) > 90.0f) return KIN_BASE_RANGE;
    previous = result.pose;
  }
  return KIN_OK;
}
