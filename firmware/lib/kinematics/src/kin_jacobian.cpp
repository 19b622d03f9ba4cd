// The Jacobian solvers in float: the paper's pseudo-inverse iteration as a point-to-point
// solver (kin_solve_with), and the Cartesian line step (kin_line_step).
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
#include "kin_math_float.h"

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
#define KIN_JACOBIAN_MAX_BASE_STEP_DEG 20.0f  // a line step turns the base at most this far
#endif
#ifndef KIN_LINE_STEPS
#define KIN_LINE_STEPS 6                 // Newton steps per line step: a point a few mm on takes two or three
#endif
#define KIN_NO_TURN_DEG 1e9f             // no orientation found yet
#define KIN_COLD_SEEDS 3                 // cold starts, each leaning forward and back


// From `pose` toward `target` (x, y, z mm, and its pitch when it has one; without one the
// position alone, the paper's iteration, so the pitch moves as little as the position lets
// it): the base by atan2, facing the target or leaning back, whichever turns it less, the
// planar chain by kin_planar_newton. A strict solve is a line step's: within
// KIN_LINE_TOLERANCE_MM in at most KIN_LINE_STEPS, a pinned wrist that would have to go
// past its limit (or the elbow to its other side) failing it, the base turning at most KIN_JACOBIAN_MAX_BASE_STEP_DEG (else KIN_BASE_RANGE). `pose` ends at
// the last pose tried.
static kin_status kin_newton_to(const kin_geometry *g, const kin_target *target, bool strict, kin_pose *pose,
                                uint8_t *iterations)
{
  float turn = KIN_NO_TURN_DEG, base = 0;
  kin_planar_aim planar;
  // The two orientations are half a turn apart: one within a quarter turn is the nearer.
  for (uint8_t turned = 0; turned < 2 && turn > 90.0f; ++turned) {
    float heading, reach;
    if (kin_orient(g, &target->x, pose, turned, &heading, &reach) && fabsf(heading - pose->base) < turn) {
      turn = fabsf(heading - pose->base);
      base = heading;
      planar.goal[0] = reach;
    }
  }
  *iterations = 0;
  // Neither orientation within the base range (the turn still KIN_NO_TURN_DEG, far above any
  // turn between two sane angles), or a line step's base turning too far.
  if (turn > (strict ? KIN_JACOBIAN_MAX_BASE_STEP_DEG : 1e8f)) return KIN_BASE_RANGE;
  planar.goal[1] = target->z - g->base_h;
  memcpy(planar.link, &g->L1, sizeof(planar.link));
  planar.sum = target->pitch + 90.0f;
  planar.pinned = target->has_pitch;
  if (planar.pinned) {
    float offset[2];
    kin_math_float::polar(g->L3, planar.sum * KIN_DEG, &offset[0], &offset[1]);
    for (uint8_t k = 0; k < 2; ++k) planar.goal[k] -= offset[k];
    planar.link[2] = 0;
  }
  planar.damping = KIN_JACOBIAN_DAMPING_MM * KIN_JACOBIAN_DAMPING_MM;
  planar.cap = strict ? KIN_LINE_STEPS : KIN_JACOBIAN_ITERATIONS;
  planar.tolerance_squared = strict ? KIN_LINE_TOLERANCE_MM * KIN_LINE_TOLERANCE_MM
                                    : KIN_JACOBIAN_TOLERANCE_MM * KIN_JACOBIAN_TOLERANCE_MM;
  planar.strict = strict;
  pose->base = base;
  return kin_planar_newton(g, &planar, pose->joint, iterations);
}

// Both Jacobian solvers: the checks, the iteration into *pose from `warm`, or cold (never
// strict) from elbows bent 90, 60 and 30 deg, leaning forward and then back (the straight
// arm is singular) until a start converges, and why it failed (a local iteration proves
// nothing about reachability, so the closed form tells; KIN_OK from it: the iteration's
// status stands). *iterations, 0 on entry, counts the steps of every start.
KIN_NOINLINE static kin_status kin_jacobian_to(const kin_geometry *g, const kin_target *target, const kin_pose *warm,
                                               bool strict, kin_pose *pose, uint8_t *iterations)
{
  kin_status status = kin_check(g, target, warm);
  if (status != KIN_OK) return status;
  for (uint8_t attempt = 0; attempt < (warm ? 1 : 2 * KIN_COLD_SEEDS); ++attempt) {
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
    status = kin_newton_to(g, target, strict, pose, &used);
    *iterations = (uint8_t)(*iterations + used);
    if (status == KIN_OK) return KIN_OK;
  }
  kin_result closed;
  const kin_status reachable = kin_closed_solve(g, target, warm, &closed);
  return reachable != KIN_OK ? reachable : status;
}

static kin_status kin_solve_jacobian(const kin_geometry *g, const kin_target *target, const kin_pose *warm,
                                     kin_result *result)
{
  memset(result, 0, sizeof(*result));
  const kin_status status = kin_jacobian_to(g, target, warm, false, &result->pose, &result->iterations);
  if (status == KIN_OK) {
    kin_tip tip;
    kin_tip_of(g, &result->pose, &tip);
    float squares = 0;
    for (uint8_t k = 0; k < 3; ++k) {
      const float miss = (&tip.x)[k] - (&target->x)[k];
      (&result->x)[k] = (&tip.x)[k];
      squares += miss * miss;
    }
    result->pitch = tip.pitch;
    result->residual = sqrtf(squares);
  }
  return result->status = status;
}

kin_status kin_solve_with(kin_solver solver, const kin_geometry *geometry, const kin_target *target,
                          const kin_pose *warm, kin_result *result)
{
  if (solver == KIN_SOLVER_JACOBIAN) return kin_solve_jacobian(geometry, target, warm, result);
  return kin_closed_solve(geometry, target, warm, result);
}

kin_status kin_line_step(const kin_geometry *geometry, const kin_pose *now, const kin_tip *point, kin_pose *next)
{
  if (!now) return KIN_BAD_INPUT;  // a line step starts from a pose, never cold
  kin_target target;
  memcpy(&target.x, &point->x, 4 * sizeof(float));
  target.has_pitch = 1;
  // Worked on a copy: `next` may be `now`, which a failure hands back.
  kin_pose pose;
  uint8_t steps = 0;
  const kin_status status = kin_jacobian_to(geometry, &target, now, true, &pose, &steps);
  if (status == KIN_OK) *next = pose;
  else if (next != now) *next = *now;
  return status;
}
