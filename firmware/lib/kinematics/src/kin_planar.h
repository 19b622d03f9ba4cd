// The planar 3-link closed form of kin_solve (float) and kin_solve_fixed, one algorithm:
//   1. the 2-link solution for the wrist point at the goal sum (pitch + 90 deg), both
//      elbow branches, checked by the chain's forward kinematics where the number format
//      rounds (fixed point);
//   2. without a requested pitch, when the goal sum fails: the feasible sum nearest it,
//      from the poses that end the feasible arcs of sums (one joint held on a limit, or
//      the elbow straight or folded), each a 2-link closed form;
//   3. near full stretch in a number format that rounds: a pose just past a limit redone
//      with that joint pinned on it, which leaves a 2-link problem in closed form.
// Angles wrapped to one turn, poses clamped onto the joint limits.
//
// The number policy M (kin_math_float.h, kin_math_fixed.h) supplies the types and the
// arithmetic kernels.
// Internal header: included by the solver sources only.
#ifndef HUEPICK_KIN_PLANAR_H
#define HUEPICK_KIN_PLANAR_H

#include <stdint.h>
#include <string.h>

#include "kinematics.h"
#include "kin_trig.h"

template <class M>
struct kin_planar {
  typedef typename M::Angle Angle;
  typedef typename M::Length Length;
  typedef typename M::Model Model;

  enum { NO_PIN = 255 };  // no limit pinned

  struct problem {
    const Model *model;
    Length reach, height;      // signed reach, height above the shoulder axis
    Angle goal_sum;            // j1 + j2 + j3 wanted (pitch + 90 deg)
    uint8_t has_pitch;         // the goal sum is a requirement, not a preference
    int8_t warm_elbow;         // sign of the warm pose's elbow, 0 on a cold start
    Length tip[2];             // reach and height of the solution's tip, as the solver computed it
    Length goal_offset[2];     // the last link's (reach, height) at the goal sum: the wrist point's offset
    uint8_t near_pin;          // a goal-sum pose just past one limit: that limit's pin (else NO_PIN)
  };

  static Angle wrap(Angle a) { return M::wrap(a); }

  static bool within_limits(const Model *m, uint8_t j, Angle a)
  {
    return a >= m->lower[j] - M::limit_slack() && a <= m->upper[j] + M::limit_slack();
  }

  static Angle clamp(const Model *m, uint8_t j, Angle a)
  {
    if (a < m->lower[j]) return m->lower[j];
    if (a > m->upper[j]) return m->upper[j];
    return a;
  }

  // The wrist-joint angle that completes `sum`, wrapped; false when out of its limits.
  static bool complete_wrist(const Model *m, Angle sum, Angle joint[3])
  {
    joint[2] = wrap(sum - joint[0] - joint[1]);
    if (!within_limits(m, 2, joint[2])) return false;
    joint[2] = clamp(m, 2, joint[2]);
    return true;
  }

  // The closed-form 2-link solution for the wrist point at a sum, both branches at once:
  // M::shoulder(solution, positive elbow), elbow = +-elbow. False when the wrist point is
  // out of reach.
  typedef typename M::TwoLink two_link_solution;

  // The 2-link solution at the goal sum: the wrist point is the target less the last link.
  static bool solve_two_link(const problem *p, two_link_solution *solution)
  {
    return M::two_link(p->model, p->reach - p->goal_offset[0], p->height - p->goal_offset[1], solution);
  }

  // Joints clamped onto their ranges; false when one lay past its limit by more than the
  // rounding slack.
  KIN_NOINLINE static bool clamp_joints(problem *p, Angle joint[3])
  {
    const Model *m = p->model;
    Angle overshoot = 0;
    bool feasible = true;
    uint8_t pin = NO_PIN;
    for (uint8_t j = 0; j < 3; ++j) {
      const Angle clamped = clamp(m, j, joint[j]);
      if (clamped != joint[j]) {
        const Angle past = M::magnitude(joint[j] - clamped);
        if (past > M::limit_slack()) feasible = false;
        if (M::rounds_near_stretch) {
          overshoot += past;
          pin = (uint8_t)(2 * j + (joint[j] > clamped ? 1 : 0));
        }
      }
      joint[j] = clamped;
    }
    // Clamping moves the tip (0.05 deg is 0.13 mm on a 150 mm link): a pose just past a
    // limit is worth redoing with that joint on it.
    if (pin != NO_PIN && overshoot <= M::near_limit()) p->near_pin = pin;
    return feasible;
  }

  // The joints of one branch, clamped onto their ranges (clamp_joints).
  KIN_NOINLINE static bool branch_joints(problem *p, Angle sum, const two_link_solution *solution, bool positive_elbow,
                                         Angle joint[3])
  {
    joint[0] = wrap(M::shoulder(solution, positive_elbow));
    joint[1] = wrap(positive_elbow ? solution->elbow : -solution->elbow);
    joint[2] = wrap(sum - joint[0] - joint[1]);
    return clamp_joints(p, joint);
  }

  static bool preferred_elbow(const problem *p)
  {
    if (p->warm_elbow) return p->warm_elbow > 0;
    return p->reach >= 0;  // elbow up on either side of the base
  }

  // Both branches at the goal sum, the preferred elbow first.
  KIN_NOINLINE static bool solve_at_goal(problem *p, Angle joint[3])
  {
    two_link_solution solution;
    const Angle sum = p->goal_sum;
    if (!solve_two_link(p, &solution)) return false;
    bool elbow = preferred_elbow(p);
    for (uint8_t branch = 0; branch < 2; ++branch, elbow = !elbow) {
      if (!branch_joints(p, sum, &solution, elbow, joint)) continue;
      if (settle(p, joint)) return true;
    }
    return false;
  }

  // A pin names a joint limit: joint * 2 + (0 lower, 1 upper limit). With one joint
  // pinned the other two form a 2-link problem with a closed-form answer.
  // solve_free's two more hold the elbow straight (6) and folded (7).
  enum { LIMIT_PINS = 6, FREE_PINS = 8 };
  static uint8_t pin_joint(uint8_t pin) { return pin < LIMIT_PINS ? pin >> 1 : 1; }
  static Angle limit_value(const Model *m, uint8_t pin) { return pin & 1 ? m->upper[pin >> 1] : m->lower[pin >> 1]; }
  static Angle pin_value(const Model *m, uint8_t pin)
  {
    if (pin >= LIMIT_PINS) return pin == LIMIT_PINS ? 0 : M::half_turn();
    return limit_value(m, pin);
  }

  // The two poses (the branches of the 2-link problem left) with the pin's joint at its
  // value and the tip on the target; false when the other two joints cannot reach.
  KIN_NOINLINE static bool pinned_poses(const problem *p, uint8_t pin, Angle pose[2][3])
  {
    const Model *m = p->model;
    const uint8_t pinned = pin_joint(pin);
    const Angle value = pin_value(m, pin);
    Length reach = p->reach, height = p->height, across, along, rest[2] = {m->link[1], m->link[2]};
    Angle turn = 0;
    M::polar(m->link[pinned], value, &across, &along);
    if (pinned == 0) {
      // The elbow stands still: the other two links reach from it.
      reach -= across;
      height -= along;
    } else {
      // Two links at a fixed angle are one rigid link, turned from the first one's direction.
      along += m->link[pinned - 1];
      turn = M::aim(across, along);
      rest[0] = m->link[0];
      rest[pinned - 1] = M::distance(across, along);
    }
    two_link_solution solution;
    if (!M::two_link_lengths(rest[0], rest[1], reach, height, &solution)) return false;
    for (uint8_t branch = 0; branch < 2; ++branch) {
      Angle *joint = pose[branch];
      joint[0] = M::shoulder(&solution, branch == 1);  // the 2-link's first link, from vertical
      joint[1] = branch ? solution.elbow : -solution.elbow;
      if (pinned == 0) {
        joint[2] = joint[1];
        joint[1] = joint[0] - value;
        joint[0] = value;
      } else {
        joint[pinned - 1] -= turn;
        if (pinned == 1) joint[2] = joint[1] + turn - value;
        joint[pinned] = value;
      }
      for (uint8_t j = 0; j < 3; ++j) joint[j] = wrap(joint[j]);
    }
    return true;
  }

  static Angle pose_sum(const Angle pose[3]) { return wrap(pose[0] + pose[1] + pose[2]); }

  static Angle apart(Angle a, Angle b)
  {
    Angle difference = wrap(a - b);
    return difference < 0 ? -difference : difference;
  }

  // The tip of clamped closed-form joints, as the number format confirms it on the target.
  static bool settle(problem *p, Angle joint[3]) { return M::confirm(p->model, joint, p->reach, p->height, p->tip); }

  // A closed-form pose within the limits (up to rounding, then clamped) that settles.
  KIN_NOINLINE static bool accept_pose(problem *p, const Angle pose[3], Angle joint[3])
  {
    const Model *m = p->model;
    for (uint8_t j = 0; j < 3; ++j) {
      if (!within_limits(m, j, pose[j])) return false;
      joint[j] = clamp(m, j, pose[j]);
    }
    return settle(p, joint);
  }

  // The pin's two poses, the one nearer the goal sum first, each no farther from it than
  // `within`.
  KIN_NOINLINE static bool solve_at_pin(problem *p, uint8_t pin, Angle within, Angle joint[3])
  {
    Angle pose[2][3];
    if (!pinned_poses(p, pin, pose)) return false;
    Angle off[2];
    for (uint8_t branch = 0; branch < 2; ++branch) off[branch] = apart(pose_sum(pose[branch]), p->goal_sum);
    uint8_t branch = off[1] < off[0] ? 1 : 0;
    for (uint8_t tried = 0; tried < 2; ++tried, branch = (uint8_t)(1 - branch))
      if (off[branch] <= within && accept_pose(p, pose[branch], joint)) return true;
    return false;
  }

  // The closed form at another sum: the wrist point moves with the last link.
  static bool solve_at_sum(problem *p, Angle sum, Angle joint[3])
  {
    p->goal_sum = wrap(sum);
    M::wrist_offset(p->model, p->goal_sum, &p->goal_offset[0], &p->goal_offset[1]);
    return solve_at_goal(p, joint);
  }

  // Without a requested pitch, when the goal sum fails: the feasible sum nearest it. The
  // feasible sums form arcs, and at an arc's end one constraint is active: a joint on a
  // limit, or the elbow straight or folded (the wrist point on its annulus's rim). Each
  // end is so a pose with one joint held at a value (pinned_poses), a 2-link problem in
  // closed form, and the nearest feasible sum is the sum of the nearest of those poses
  // within every limit: a handful of closed-form solves and no search, exact even where
  // the feasible window is a single point (a corner of the workspace).
  KIN_NOINLINE static bool solve_free(problem *p, Angle joint[3])
  {
    // The nearest first; a pose the number format cannot confirm (fixed point, at a
    // corner) gives way to the next.
    for (Angle passed = -1;;) {
      Angle nearest = M::turn();
      for (uint8_t pin = 0; pin < FREE_PINS; ++pin) {
        Angle pose[2][3];
        if (!pinned_poses(p, pin, pose)) continue;
        for (uint8_t branch = 0; branch < 2; ++branch) {
          Angle *held = pose[branch];
          const Angle off = apart(held[0] + held[1] + held[2], p->goal_sum);
          if ((M::rounds_near_stretch && off <= passed) || off >= nearest || !clamp_joints(p, held)) continue;
          nearest = off;
          memcpy(joint, held, 3 * sizeof(Angle));
        }
      }
      // The held pose itself: near full stretch the sum's own closed form moves the elbow
      // by the square root of its rounding, enough to break the limit the pose is held on.
      if (nearest == M::turn()) return false;
      if (settle(p, joint)) return true;
      if (!M::rounds_near_stretch) return false;  // only a rounding format skips a pose
      passed = nearest;
    }
  }

  // The goal sum kept and the near pin's joint on its limit: the wrist point fixes the
  // rest up to the one direction left free, which the chain then confirms.
  KIN_NOINLINE static bool solve_pinned_at_goal(problem *p, Angle joint[3])
  {
    const Model *m = p->model;
    const uint8_t pinned = p->near_pin >> 1;
    const Angle value = limit_value(m, p->near_pin), sum = p->goal_sum;
    Length wrist_reach = p->reach - p->goal_offset[0], wrist_height = p->height - p->goal_offset[1];
    // One link's vector at a known angle: the upper arm at the pinned shoulder, the forearm
    // at the absolute angle sum - wrist with the wrist pinned, or the forearm relative to
    // the upper arm with the elbow pinned.
    const Angle angle = pinned == 2 ? sum - value : value;
    Length across, along;
    M::polar(m->link[pinned == 0 ? 0 : 1], angle, &across, &along);
    // Elbow pinned: the two links are one rigid link, turned from the upper arm. Else the
    // free link runs from the elbow to the wrist point (shoulder pinned: the forearm's
    // absolute angle) or from the shoulder to the elbow (wrist pinned: the shoulder's
    // angle).
    Length aim_reach = wrist_reach - across, aim_height = wrist_height - along;
    if (pinned == 1) {
      aim_reach = across;
      aim_height = along + m->link[0];
    }
    const Angle toward = M::aim(aim_reach, aim_height);
    Angle pose[3];
    if (pinned == 1) {
      pose[0] = M::aim(wrist_reach, wrist_height) - toward;
      pose[1] = value;
    } else {
      pose[0] = pinned == 0 ? value : toward;
      pose[1] = pinned == 0 ? toward - value : angle - toward;
    }
    pose[2] = sum - pose[0] - pose[1];
    for (uint8_t j = 0; j < 3; ++j) pose[j] = wrap(pose[j]);
    return accept_pose(p, pose, joint);
  }

  // Why the planar problem has no solution, from the chain's own forward kinematics: a
  // requested pitch (`with_pitch`) whose wrist point is out of the elbow's span, the target
  // beyond the farthest the chain reaches (elbow and wrist as straight as allowed) or
  // nearer than the nearest (both at a corner of their ranges: exact for ranges like the
  // default +-90 deg), else the joint limits.
  KIN_NOINLINE static kin_status classify(const problem *p, bool with_pitch)
  {
    const Model *m = p->model;
    const Length slack = M::reach_slack();
    Length position[2];
    if (with_pitch) {
      Length offset_reach, offset_height;
      M::wrist_offset(m, p->goal_sum, &offset_reach, &offset_height);
      const Length wrist = M::distance(p->reach - offset_reach, p->height - offset_height);
      if (wrist > m->link[0] + m->link[1] + slack) return KIN_TOO_FAR;
      if (wrist + slack < M::magnitude(m->link[0] - m->link[1])) return KIN_TOO_CLOSE;
    }
    const Length distance = M::distance(p->reach, p->height);
    Angle joint[3] = {0, clamp(m, 1, 0), clamp(m, 2, 0)};
    M::tip(m, joint, position);
    if (distance > M::distance(position[0], position[1]) + slack) return KIN_TOO_FAR;
    Length nearest = m->link[0] + m->link[1] + m->link[2];
    for (uint8_t corner = 0; corner < 4; ++corner) {
      joint[1] = corner & 1 ? m->upper[1] : m->lower[1];
      joint[2] = corner & 2 ? m->upper[2] : m->lower[2];
      M::tip(m, joint, position);
      const Length reach = M::distance(position[0], position[1]);
      if (reach < nearest) nearest = reach;
    }
    if (distance + slack < nearest) return KIN_TOO_CLOSE;
    return KIN_JOINT_LIMITS;
  }

  static bool solve(problem *p, Angle joint[3])
  {
    p->near_pin = NO_PIN;
    if (solve_at_sum(p, p->goal_sum, joint)) return true;
    // Near full stretch the rounding of the wrist point moves the elbow by tenths of a
    // degree (in a number format that rounds that much: M::rounds_near_stretch): a pose
    // just past a limit is redone with that joint on it, the pitch then off by about as
    // much as the rounding.
    if (M::rounds_near_stretch && p->near_pin != NO_PIN) {
      if (p->has_pitch && solve_pinned_at_goal(p, joint)) return true;
      if (solve_at_pin(p, p->near_pin, M::pitch_slack(), joint)) return true;
    }
    return !p->has_pitch && solve_free(p, joint);
  }

};

#endif
