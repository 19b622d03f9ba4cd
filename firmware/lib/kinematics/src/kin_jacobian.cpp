// The Jacobian solvers in float: the paper's pseudo-inverse iteration as a point-to-point
// solver (kin_solve_with), and the Cartesian line step (kin_line_step) with its whole-path
// check (kin_check_line). Both are one Newton iteration, kin_newton.
//
// Rotated into the arm's plane, the 3x4 Jacobian of (x, y, z, pitch) by (base, shoulder,
// elbow, wrist) splits into the base alone (the tangential direction, d/dbase = reach) and
// the planar block, so its damped pseudo-inverse is a scalar and, the pitch taken by the
// joint sum, a damped 2-row solve (kin_newton_step).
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
#ifndef KIN_JACOBIAN_PITCH_TOLERANCE_DEG
#define KIN_JACOBIAN_PITCH_TOLERANCE_DEG 0.02f  // a required pitch is met this closely
#endif
#ifndef KIN_JACOBIAN_DAMPING_MM
#define KIN_JACOBIAN_DAMPING_MM 1.0f     // lambda: below this singular value a direction is damped
#endif
#ifndef KIN_JACOBIAN_MAX_STEP_DEG
#define KIN_JACOBIAN_MAX_STEP_DEG 20.0f  // largest joint change per iteration: the model is linear only nearby
#endif
#ifndef KIN_LINE_END_MM
#define KIN_LINE_END_MM 0.002f           // the frame that reaches the goal ends this close to it
#endif
#ifndef KIN_LINE_REFINEMENTS
#define KIN_LINE_REFINEMENTS 4           // Newton steps per frame: a frame's step is small, one or two suffice
#endif
#ifndef KIN_CHECK_LINE_SAMPLES
#define KIN_CHECK_LINE_SAMPLES 200       // most points kin_check_line solves
#endif
#define KIN_COLD_SEEDS 3                 // cold starts: the elbow bent 0, +30 and -30 deg
#define KIN_AT_LIMIT_DEG 1e-4f           // a joint this close to a limit counts as on it

// A pose's tip (world x, y, z mm, pitch deg: a kin_tip's fields as an array), the base's
// direction, and the chain from each joint to the tip (reach and height from vertical):
// the planar Jacobian's columns, d(radial, height)/d joint = (height, -reach) per radian.
typedef struct {
  float tip[4];
  float cosine, sine;
  float tail[2][KIN_JOINTS];  // [0] reach, [1] height of the links from joint k on
} kin_state;


KIN_NOINLINE static void kin_state_at(const kin_geometry *g, const kin_pose *pose, kin_state *s)
{
  float along_sin[KIN_JOINTS], along_cos[KIN_JOINTS], reach = 0, height = 0;
  kin_link_terms(&g->L1, pose->joint, KIN_DEG, along_sin, along_cos);
  for (int8_t k = 2; k >= 0; --k) {
    s->tail[0][k] = reach += along_sin[k];
    s->tail[1][k] = height += along_cos[k];
  }
  kin_sincos((g->arm_yaw + pose->base) * KIN_DEG, &s->sine, &s->cosine);
  s->tip[0] = g->arm_x + reach * s->cosine;
  s->tip[1] = g->arm_y + reach * s->sine;
  s->tip[2] = g->base_h + height;
  s->tip[3] = kin_pitch_of(pose->joint[0] + pose->joint[1] + pose->joint[2]);
}


// delta = to - from over a tip's four fields, the pitch's the short way round; returns
// the distance in mm.
KIN_NOINLINE static float kin_tip_delta(const float from[4], const float to[4], float delta[4])
{
  for (uint8_t k = 0; k < 4; ++k) delta[k] = to[k] - from[k];
  delta[3] = kin_wrap(delta[3], 180.0f);
  return kin_hypot(kin_hypot(delta[0], delta[1]), delta[2]);
}

// Whether a step moves `value`, on a limit of [low, high] already, further out.
KIN_NOINLINE static bool kin_pushes_out(float value, float step, float low, float high)
{
  return (value <= low + KIN_AT_LIMIT_DEG && step < 0) || (value >= high - KIN_AT_LIMIT_DEG && step > 0);
}

// One damped Newton step of `pose` by the error (radial mm, height mm, pitch rad,
// tangential mm). The base moves by the tangential error alone (its column is orthogonal
// to the plane's: a damped 1x1 pseudo-inverse). A required pitch needs the joint sum to
// turn by its error: the wrist makes up what the other two turn, and they move the wrist
// point, so their columns are the chain's less the wrist's and the error is less the
// wrist's share; with the pitch free (or the wrist held) the three columns take the
// position alone. Either way a damped 2-row pseudo-inverse (kin_damped_solve). A joint on
// a limit that the step pushes further out is held (its column left out) and the others
// take its share; the largest joint change is clamped. Returns whether a limit held one.
KIN_NOINLINE static bool kin_newton_step(const kin_geometry *g, kin_pose *pose, const kin_state *s, const float error[4],
                                         bool pitch_free)
{
  const float reach = s->tail[0][0];
  float base_step = reach * error[3] / (reach * reach + KIN_JACOBIAN_DAMPING_MM * KIN_JACOBIAN_DAMPING_MM) / KIN_DEG;
  uint8_t held = 0, was;
  if (kin_pushes_out(pose->base, base_step, g->base_min, g->base_max)) base_step = 0, held = 8;
  float step[KIN_JOINTS];
  do {
    was = held;
    const bool by_sum = !pitch_free && !(held & 4);
    const float turn = by_sum ? error[2] : 0.0f;
    float jacobian[2][KIN_JOINTS], planar[2];
    for (uint8_t r = 0; r < 2; ++r) {
      // d(radial, height)/d joint k = (height, -reach) of the chain from joint k on.
      float *row = jacobian[r];
      const float *tail = s->tail[1 - r];
      for (uint8_t k = 0; k < KIN_JOINTS; ++k) row[k] = r ? -tail[k] : tail[k];
      const float wrist = by_sum ? row[2] : 0.0f;  // the wrist's column then comes out 0
      planar[r] = error[r] - wrist * turn;
      for (uint8_t k = 0; k < KIN_JOINTS; ++k) row[k] = held >> k & 1 ? 0.0f : row[k] - wrist;
    }
    kin_damped_solve(jacobian, planar, KIN_JACOBIAN_DAMPING_MM * KIN_JACOBIAN_DAMPING_MM, step);
    if (by_sum) step[2] = turn - step[0] - step[1];
    for (uint8_t k = 0; k < KIN_JOINTS; ++k)
      if (kin_pushes_out(pose->joint[k], step[k], g->joint_min[k], g->joint_max[k])) held |= (uint8_t)(1 << k);
  } while (held != was);
  float largest = KIN_JACOBIAN_MAX_STEP_DEG * KIN_DEG;
  for (uint8_t k = 0; k < KIN_JOINTS; ++k)
    if (fabsf(step[k]) > largest) largest = fabsf(step[k]);
  const float scale = KIN_JACOBIAN_MAX_STEP_DEG / largest;  // to degrees, clamped
  pose->base = kin_clamp(pose->base + base_step, g->base_min, g->base_max);
  for (uint8_t k = 0; k < KIN_JOINTS; ++k)
    pose->joint[k] = kin_clamp(pose->joint[k] + step[k] * scale, g->joint_min[k], g->joint_max[k]);
  return held != 0;
}

// Newton from `pose` (`s` its state) toward the world tip `aim` (mm, pitch deg), the pitch
// required or free (`pitch_free`: the position alone, the paper's iteration, so the pitch
// moves as little as the position lets it). KIN_OK once within `tolerance` mm (and the
// pitch within its tolerance); after `cap` steps within `last_tolerance`, else
// KIN_JOINT_LIMITS when a limit held a joint, or KIN_NOT_CONVERGED. `pose` and `s` end at
// the last pose tried; *iterations counts the steps.
KIN_NOINLINE static kin_status kin_newton(const kin_geometry *g, kin_pose *pose, kin_state *s, const float aim[4],
                                          bool pitch_free, uint8_t cap, float tolerance, float last_tolerance,
                                          uint8_t *iterations)
{
  bool held = false;
  for (uint8_t n = 0;; ++n) {
    float delta[4];
    kin_tip_delta(s->tip, aim, delta);
    // Rotated into the arm's plane: radial, height, pitch (rad), tangential.
    const float error[4] = {delta[0] * s->cosine + delta[1] * s->sine, delta[2], pitch_free ? 0.0f : delta[3] * KIN_DEG,
                            delta[1] * s->cosine - delta[0] * s->sine};
    const float miss = kin_hypot(kin_hypot(error[0], error[3]), error[1]);
    *iterations = n;
    if (fabsf(error[2]) <= KIN_JACOBIAN_PITCH_TOLERANCE_DEG * KIN_DEG &&
        miss <= (n == cap ? last_tolerance : tolerance))
      return KIN_OK;
    if (n == cap) return held ? KIN_JOINT_LIMITS : KIN_NOT_CONVERGED;
    if (kin_newton_step(g, pose, s, error, pitch_free)) held = true;
    kin_state_at(g, pose, s);
  }
}

static void kin_target_of(const float tip[4], kin_target *target)
{
  memcpy(&target->x, tip, 4 * sizeof(float));
  target->has_pitch = 1;
}

// The start of point-solve attempt `attempt`: facing the target (even), then leaning back
// (odd); the warm pose's joints, else cold seed attempt / 2: the goal's sum shared out, the
// elbow bent by the seed (0, +30, -30 deg: away from the singular straight arm), mirrored
// for a target leaning back. False where the base cannot face that way.
KIN_NOINLINE static bool kin_start_of(const kin_geometry *g, const kin_target *target, const kin_pose *warm,
                                      uint8_t attempt, float goal_sum, kin_pose *pose)
{
  float reach;
  if (!kin_orient(g, &target->x, warm, attempt & 1, &pose->base, &reach)) return false;
  const uint8_t seed = attempt >> 1;
  const float bend = seed == 0 ? 0.0f : (seed == 1 ? 30.0f : -30.0f);
  for (uint8_t k = 0; k < KIN_JOINTS; ++k) {
    const float share = goal_sum * (1.0f / 3) + bend * (k == 1 ? 2 : -1);
    pose->joint[k] = kin_clamp(warm ? kin_wrap(warm->joint[k], 180.0f) : (reach < 0 ? -share : share),
                               g->joint_min[k], g->joint_max[k]);
  }
  return true;
}

// The Jacobian point solve of a checked target into `result`; KIN_OK, or the last
// iteration's failure with result->iterations set. Out of line: its iteration state is off
// the stack before the closed form runs to tell why it failed.
KIN_NOINLINE static kin_status kin_iterate_to(const kin_geometry *g, const kin_target *target, const kin_pose *warm,
                                              kin_result *result)
{
  kin_status status = KIN_NOT_CONVERGED;
  const float goal_sum = kin_goal_sum(g, target) * (1.0f / KIN_DEG);
  const float aim[4] = {target->x, target->y, target->z, goal_sum - 90.0f};
  uint8_t used = 0;
  for (uint8_t attempt = 0; attempt < 2 * (warm ? 1 : KIN_COLD_SEEDS); ++attempt) {
    kin_pose *pose = &result->pose;
    if (!kin_start_of(g, target, warm, attempt, goal_sum, pose)) continue;
    kin_state s;
    kin_state_at(g, pose, &s);
    uint8_t iterations;
    status = kin_newton(g, pose, &s, aim, !target->has_pitch, KIN_JACOBIAN_ITERATIONS, KIN_JACOBIAN_TOLERANCE_MM,
                        KIN_JACOBIAN_TOLERANCE_MM, &iterations);
    used = (uint8_t)(used + iterations);
    if (status != KIN_OK) continue;
    memcpy(&result->x, s.tip, 3 * sizeof(float));
    result->pitch = s.tip[3];
    float delta[4];
    result->residual = kin_tip_delta(s.tip, &target->x, delta);
    break;
  }
  result->iterations = used;
  return status;
}

static kin_status kin_solve_jacobian(const kin_geometry *g, const kin_target *target, const kin_pose *warm,
                                     kin_result *result)
{
  memset(result, 0, sizeof(*result));
  kin_status status = kin_check(g, target, warm);
  if (status == KIN_OK && kin_iterate_to(g, target, warm, result) == KIN_OK) return result->status = KIN_OK;
  if (status == KIN_OK) {
    // A local iteration proves nothing about reachability: the closed form tells why.
    const uint8_t used = result->iterations;
    status = kin_closed_solve(g, target, warm, result);
    memset(result, 0, sizeof(*result));
    result->iterations = used;
    if (status == KIN_OK) status = KIN_NOT_CONVERGED;
  }
  return result->status = status;
}

kin_status kin_solve_with(kin_solver solver, const kin_geometry *geometry, const kin_target *target,
                          const kin_pose *warm, kin_result *result)
{
  if (solver == KIN_SOLVER_JACOBIAN) return kin_solve_jacobian(geometry, target, warm, result);
  return kin_closed_solve(geometry, target, warm, result);
}

// The frame of kin_line_step, its input checked: `point` gets the frame's point on the line.
// Out of line: its iteration state is off the stack before the closed form runs to tell
// why a frame failed.
KIN_NOINLINE static kin_status kin_line_frame(const kin_geometry *g, const kin_pose *now, const kin_tip *goal,
                                              float max_mm, float max_pitch_deg, kin_pose *next, float point[4])
{
  // The frame's point on the line: as far as both limits allow.
  kin_pose pose = *now;
  kin_state s;
  kin_state_at(g, &pose, &s);
  float delta[4];
  const float distance = kin_tip_delta(s.tip, &goal->x, delta);
  float fraction = 1.0f;
  if (distance > max_mm) fraction = max_mm / distance;
  const float turn = fabsf(delta[3]) * fraction;
  if (turn > max_pitch_deg) fraction *= max_pitch_deg / turn;
  const bool last = fraction >= 1.0f;
  for (uint8_t k = 0; k < 4; ++k) point[k] = last ? (&goal->x)[k] : s.tip[k] + delta[k] * fraction;
  // The last frame is refined onto the goal itself, as far as the refinements go.
  uint8_t iterations;
  const kin_status status = kin_newton(g, &pose, &s, point, false, KIN_LINE_REFINEMENTS,
                                       last ? KIN_LINE_END_MM : KIN_LINE_TOLERANCE_MM, KIN_LINE_TOLERANCE_MM,
                                       &iterations);
  if (status == KIN_OK) *next = pose;
  return status;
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
  if (!(max_mm > 0) || !(max_pitch_deg > 0) || isinf(max_mm) || isinf(max_pitch_deg)) return KIN_BAD_INPUT;
  float point[4];
  status = kin_line_frame(geometry, now, goal, max_mm, max_pitch_deg, next, point);
  if (status == KIN_OK) return KIN_OK;
  // Off the line: the closed form tells whether the point is reachable at all.
  kin_target_of(point, &target);
  kin_result closed;
  const kin_status reachable = kin_closed_solve(geometry, &target, now, &closed);
  return reachable != KIN_OK ? reachable : status;
}

kin_status kin_check_line(const kin_geometry *geometry, const kin_tip *from, const kin_tip *to, float step_mm)
{
  if (!from || !to || !(step_mm > 0) || isinf(step_mm)) return KIN_BAD_INPUT;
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
