// The Jacobian solvers of kin_solve_with(KIN_SOLVER_JACOBIAN) and kin_line_step, in float
// (kin_jacobian.cpp) and in fixed point (kin_jacobian_fixed.cpp): one algorithm,
//   1. the target checked, and the base turned by atan2 to the orientation (facing the
//      target, or leaning back) that turns it less from where it is; a line step turns it
//      at most KIN_JACOBIAN_MAX_BASE_STEP_DEG;
//   2. in the arm's plane, the point driven: the tip (pitch free, the paper's 2x3 Jacobian
//      by all three joints), or with the pitch pinned the wrist point, the target less the
//      last link at the goal sum (pitch + 90 deg), by shoulder and elbow, the wrist taking
//      the rest of the sum;
//   3. damped Newton steps from the warm pose, or cold from elbows bent 90, 60 and 30 deg,
//      leaning forward and then back (the straight arm is singular), until a start
//      converges: joints a step takes past a limit are clamped onto it and held; a pinned
//      wrist held off its sum tries the elbow's other side once, or fails a line step, whose
//      elbow also keeps its side;
//   4. a failure told by the closed form (a local iteration proves nothing about
//      reachability; KIN_OK from it: the iteration's status stands).
//
// The number policy P (kin_jacobian_float in kin_jacobian_float.h, kin_jacobian_fixed in
// kin_jacobian_fixed.cpp) supplies the types, the conversions, the chain's forward
// kinematics and Jacobian, the damped 2-row step, the closeness test and its tolerances.
// Internal header: included by the solver sources only.
#ifndef HUEPICK_KIN_JACOBIAN_H
#define HUEPICK_KIN_JACOBIAN_H

#include <stdint.h>
#include <string.h>

#include "kinematics.h"
#include "kin_trig.h"  // KIN_NOINLINE

#ifndef KIN_JACOBIAN_ITERATIONS
#define KIN_JACOBIAN_ITERATIONS 32       // the point solver's cap, per start
#endif
#ifndef KIN_LINE_STEPS
#define KIN_LINE_STEPS 6                 // Newton steps per line step: a point a few mm on takes two or three
#endif
#ifndef KIN_JACOBIAN_MAX_BASE_STEP_DEG
#define KIN_JACOBIAN_MAX_BASE_STEP_DEG 20  // a line step turns the base at most this far
#endif
#define KIN_COLD_SEEDS 3                 // cold starts, each leaning forward and back
#define KIN_ELBOW_SIDE_DEG 1             // an elbow within this of straight has no side

template <class P>
struct kin_jacobian {
  typedef typename P::Angle Angle;
  typedef typename P::Length Length;

  // What the Newton iteration drives, in the arm's plane.
  struct aim {
    Length goal[2];                   // reach, height of the point driven
    typename P::Chain chain;          // the chain to it (without the last link when pinned)
    bool pinned;                      // the pitch pinned: the wrist point driven, the wrist completing `sum`
    Angle sum;                        // the joint sum the pinned wrist completes (modulo a turn)
    uint8_t cap;                      // most steps
    typename P::Tolerance tolerance;  // the error it stops within, as P::close reads it
    bool strict;                      // a line step: a pinned wrist held off the sum fails
  };

  // Damped least squares from joint[] (its own start) toward `a`, within `limits`: KIN_OK
  // within its tolerance (*last the error then, P::chain's, for a policy that keeps it),
  // else KIN_NOT_CONVERGED after `cap` steps or KIN_JOINT_LIMITS (strict); *iterations
  // counts the steps.
  static inline __attribute__((always_inline)) kin_status newton(const typename P::Limits *limits, const aim *a,
                                                                 Angle joint[KIN_JOINTS], Length last[2],
                                                                 uint8_t *iterations)
  {
    bool mirrored = false;
    for (uint8_t n = 0;; ++n) {
      // Into the limits, the pinned wrist taking the rest of the joint sum: a joint a step
      // took past a limit is clamped onto it and held there for the step (its column left
      // out, the others take its share). An iterate is not a pose the arm goes to, so a
      // strict solve judges only where it converges.
      uint8_t held = 0;
      for (uint8_t j = 0, bit = 1; j < KIN_JOINTS; ++j, bit <<= 1) {
        if (a->pinned && j == 2) joint[2] = P::wrap(a->sum - joint[0] - joint[1]);
        const Angle inside = P::clamp(limits, j, joint[j]);
        if (P::held(inside, joint[j])) held |= bit;
        joint[j] = inside;
      }
      Length jacobian[2][KIN_JOINTS], error[2];
      P::chain(&a->chain, joint, a->goal, error, jacobian);
      // A held joint's column steps 0.
      for (uint8_t k = 0, bit = 1; k < KIN_JOINTS; ++k, bit <<= 1)
        if (held & bit) jacobian[0][k] = jacobian[1][k] = 0;
      *iterations = n;
      if (P::close(error, a->tolerance)) {
        if (!(a->pinned && (held & 4))) {
          if (P::keeps_last_error) memcpy(last, error, sizeof(error));
          return KIN_OK;
        }
        // The other elbow side is a jump, never a line's step.
        if (a->strict) return KIN_JOINT_LIMITS;
        // The wrist point met, but the pinned wrist held off its share of the sum: the
        // elbow's other side (mirrored about the shoulder-wrist line) meets the point with
        // another sum, once.
        if (!mirrored) {
          mirrored = true;
          joint[0] = P::mirrored_shoulder(a->goal, joint[0]);
          joint[1] = -joint[1];
          continue;
        }
      }
      if (n == a->cap) return KIN_NOT_CONVERGED;
      P::step(&a->chain, jacobian, error, joint);
    }
  }

  // Where a solve ends: the checked input, the orientation, the aim.
  struct run {
    aim a;
    typename P::Orientation orientation;
    typename P::Input in;
  };

  // The base orientation nearest from's base, then the aim at it (KIN_BASE_RANGE: none, or
  // a line step's base turning too far).
  static inline __attribute__((always_inline)) kin_status aim_at(const kin_geometry *g, const kin_target *target,
                                                                 const kin_pose *from, bool strict, run *r)
  {
    const Angle base = P::base_of(from);
    Angle turn = 0;
    bool found = false;
    // The two orientations are half a turn apart: one within a quarter turn is the nearer.
    for (uint8_t turned = 0; turned < 2 && (!found || turn > P::degrees(90)); ++turned) {
      typename P::Orientation candidate;
      if (!P::orient(g, target, from, &r->in, turned, &candidate)) continue;
      const Angle off = P::magnitude(P::base_angle(&candidate) - base);
      if (!found || off < turn) {
        r->orientation = candidate;
        found = true;
        turn = off;
      }
    }
    if (!found || (strict && turn > P::degrees(KIN_JACOBIAN_MAX_BASE_STEP_DEG))) return KIN_BASE_RANGE;
    aim *a = &r->a;
    P::goal(g, target, &r->in, &r->orientation, a->goal);
    P::chain_of(g, &r->in, &a->chain);
    a->sum = P::goal_sum(target, &r->in);
    a->pinned = target->has_pitch;
    if (a->pinned) {
      Length offset[2];
      P::last_link(&a->chain, a->sum, offset);
      for (uint8_t k = 0; k < 2; ++k) a->goal[k] -= offset[k];
      P::without_last_link(&a->chain);
    }
    a->cap = strict ? KIN_LINE_STEPS : KIN_JACOBIAN_ITERATIONS;
    a->tolerance = P::tolerance(strict);
    a->strict = strict;
    return KIN_OK;
  }

  // Both solvers' iteration into *r, its own status. A `whole` result: from `from` (NULL:
  // the cold seeds, never strict), on KIN_OK P::report's result in *out; else from `from`
  // (never NULL) the pose alone, for a line step or a move from where the arm is: what the
  // firmware links. A whole result's iterations count the steps of every start. Out of
  // line, and the run its caller's: reached through a pointer, the run's fields are each one
  // instruction away.
  template <bool whole>
  KIN_NOINLINE static kin_status iterate(const kin_geometry *g, const kin_target *target, const kin_pose *from,
                                         bool strict, run *r, kin_result *out)
  {
    kin_status status = P::read(g, target, from, &r->in);
    if (status == KIN_OK) status = aim_at(g, target, from, strict, r);
    if (status != KIN_OK) return status;
    // The joints the iteration works on: the result's own pose where their format is its.
    Angle *joint = P::working_joints(&r->in, &out->pose);
    for (uint8_t attempt = 0; attempt < (whole && !from ? 2 * KIN_COLD_SEEDS : 1); ++attempt) {
      if (!whole || from) {
        P::joints_of(from, joint);
      } else {
        const Angle bent = P::degrees(30) * (attempt >> 1);
        joint[0] = bent;
        joint[1] = P::degrees(90) - bent;
        joint[2] = P::degrees(90);
        if (attempt & 1)
          for (uint8_t j = 0; j < KIN_JOINTS; ++j) joint[j] = (Angle)0 - joint[j];  // +0 for a zero bend
      }
      const Angle elbow = joint[1];
      uint8_t used;
      status = P::newton(&r->in, &r->a, joint, &used);
      if (whole) out->iterations = (uint8_t)(out->iterations + used);
      // A line is followed continuously: the elbow never crosses to its other side.
      if (strict && status == KIN_OK && P::crossed(elbow, joint[1])) status = KIN_JOINT_LIMITS;
      if (status != KIN_OK) continue;
      if (whole) return P::report(g, target, r, out);
      P::pose_of(&r->orientation, &r->in, &out->pose);
      return KIN_OK;
    }
    return status;
  }

  // The iteration, and why it failed. The checks the iteration starts with are the closed
  // form's own, so it tells their failures too.
  template <bool whole>
  static kin_status solve(const kin_geometry *g, const kin_target *target, const kin_pose *from, bool strict,
                          kin_result *out)
  {
    kin_status status;
    {
      run r;  // in a scope of its own: its stack is the closed form's below
      status = iterate<whole>(g, target, from, strict, &r, out);
    }
    if (status == KIN_OK) return KIN_OK;
    const kin_status reachable = P::closed(g, target, from);
    return reachable != KIN_OK ? reachable : status;
  }

  // kin_solve_with(KIN_SOLVER_JACOBIAN, ...): a zero pose on any failure.
  static kin_status point(const kin_geometry *g, const kin_target *target, const kin_pose *warm, kin_result *result)
  {
    memset(result, 0, sizeof(*result));
    const kin_status status = solve<true>(g, target, warm, false, result);
    if (status != KIN_OK) memset(&result->pose, 0, sizeof(result->pose));
    return result->status = status;
  }

  // kin_move_from(KIN_SOLVER_JACOBIAN, ...): the pose alone.
  static kin_status move(const kin_geometry *g, const kin_target *target, const kin_pose *now, kin_pose *pose)
  {
    if (!now) return KIN_BAD_INPUT;  // from where the arm is, never cold
    kin_result out;
    const kin_status status = solve<false>(g, target, now, false, &out);
    if (status != KIN_OK) return status;
    *pose = out.pose;
    return KIN_OK;
  }

  // kin_line_step: *next == *now on any failure; `next` may be `now`.
  static kin_status line(const kin_geometry *g, const kin_pose *now, const kin_tip *point, kin_pose *next)
  {
    if (!now || !next || !point) return KIN_BAD_INPUT;  // a line step starts from a pose, never cold
    kin_target target;
    memcpy(&target.x, &point->x, 4 * sizeof(float));
    target.has_pitch = 1;
    kin_result out;
    const kin_status status = solve<false>(g, &target, now, true, &out);
    if (status == KIN_OK) *next = out.pose;
    else if (next != now) *next = *now;
    return status;
  }
};

#endif
