// The planar 3-link solver, written once for any number type.
//
// Order of attack, cheapest first:
//   1. closed-form seed at the goal pitch (2-link solution for the wrist point, both
//      elbow branches) refined by a few damped-least-squares iterations on the wrist;
//   2. without a requested pitch: the feasible pitch closest to the goal, found by an
//      outward scan and a bisection onto the feasibility boundary, then as in 1;
//   3. position-only DLS (paper eq. 41-46, full chain) from the warm pose and from
//      restart seeds spread over the joint ranges, for the thin slivers the scan misses.
// Joint limits are applied after every iteration, angles wrapped to one turn.
//
// The number policy M supplies the types and the arithmetic kernels (kin_math_float.h,
// kin_math_fixed.h). Internal header: included by the solver sources only.
#ifndef HUEPICK_KIN_PLANAR_H
#define HUEPICK_KIN_PLANAR_H

#include <stdint.h>

#ifndef KIN_REFINE_ITERATIONS
#define KIN_REFINE_ITERATIONS 6    // DLS iterations after a closed-form seed
#endif
#ifndef KIN_RESTART_ITERATIONS
#define KIN_RESTART_ITERATIONS 24  // DLS iterations per restart seed
#endif
#ifndef KIN_PITCH_BISECTIONS
#define KIN_PITCH_BISECTIONS 7     // halvings of the scan step onto the feasibility boundary
#endif

// Restart seed `restart` (< KIN_RESTARTS) for `joint`, as a fraction of its range in 1/256.
#define KIN_RESTARTS 8
uint8_t kin_restart_fraction(uint8_t restart, uint8_t joint);

template <class M>
struct kin_planar {
  typedef typename M::Angle Angle;
  typedef typename M::Length Length;
  typedef typename M::Model Model;

  enum outcome { SOLVED, FAILED, ALMOST };  // ALMOST: stopped close to the target

  struct problem {
    const Model *model;
    Length reach, height;      // signed reach, height above the shoulder axis
    Angle goal_sum;            // j1 + j2 + j3 wanted (pitch + 90 deg)
    uint8_t has_pitch;         // the goal sum is a requirement, not a preference
    uint8_t has_warm;
    Angle warm[3];
    uint8_t has_near_miss;     // the closed-form seed that came nearest to the limits
    Angle near_miss[3];
    Angle near_miss_excess;
    Length tip[2];             // reach and height of the solution's tip, as the solver computed it
    uint8_t iterations;        // all DLS iterations, saturating
    uint8_t came_close;        // some DLS run ended within a few tolerances
  };

  static Angle wrap(Angle a)
  {
    while (a > M::half_turn()) a -= M::turn();
    while (a <= -M::half_turn()) a += M::turn();
    return a;
  }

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

  static void count_iteration(problem *p)
  {
    if (p->iterations < 255) p->iterations++;
  }

  // The wrist-joint angle that completes `sum`, wrapped; false when out of its limits.
  static bool complete_wrist(const Model *m, Angle sum, Angle joint[3])
  {
    joint[2] = wrap(sum - joint[0] - joint[1]);
    if (!within_limits(m, 2, joint[2])) return false;
    joint[2] = clamp(m, 2, joint[2]);
    return true;
  }

  // A DLS step in which joints pinned at a limit and pushed further out sit still: their
  // columns leave the Jacobian and the others take the whole error.
  static void limited_step(const Model *m, const Angle joint[3], Length jacobian[2][3], uint8_t columns,
                           const Length error[2], Angle step[3])
  {
    M::dls_step(m, jacobian, columns, error, step);
    bool pinned = false;
    for (uint8_t j = 0; j < columns; ++j) {
      if ((joint[j] <= m->lower[j] && step[j] < 0) || (joint[j] >= m->upper[j] && step[j] > 0)) {
        jacobian[0][j] = 0;
        jacobian[1][j] = 0;
        pinned = true;
      }
    }
    if (pinned) M::dls_step(m, jacobian, columns, error, step);
  }

  // The wrist follows the sum; where that would pass its limit the elbow takes up the
  // difference, so the iteration stays on poses that can be completed.
  static void keep_wrist_in_limits(const Model *m, Angle sum, Angle joint[3])
  {
    Angle wrist = wrap(sum - joint[0] - joint[1]);
    Angle excess = wrist - clamp(m, 2, wrist);
    if (excess != 0) joint[1] = clamp(m, 1, wrap(joint[1] + excess));
  }

  // DLS on shoulder and elbow with the wrist following the fixed sum: the wrist point is
  // the target, so the pitch stays exact while the position converges.
  static outcome refine_at_sum(problem *p, Angle sum, Angle joint[3], uint8_t max_iterations)
  {
    const Model *m = p->model;
    Length offset_reach, offset_height;
    M::wrist_offset(m, sum, &offset_reach, &offset_height);
    Length wrist[2] = {p->reach - offset_reach, p->height - offset_height};
    for (uint8_t n = 0;; ++n) {
      keep_wrist_in_limits(m, sum, joint);
      Length position[2];
      Length jacobian[2][3];
      M::chain(m, joint, 2, position, jacobian);
      Length error[2] = {wrist[0] - position[0], wrist[1] - position[1]};  // goal minus current
      if (M::within_tolerance(m, error, 1)) {
        p->tip[0] = position[0] + offset_reach;
        p->tip[1] = position[1] + offset_height;
        return complete_wrist(m, sum, joint) ? SOLVED : FAILED;
      }
      if (n == max_iterations) {
        if (M::within_tolerance(m, error, 8)) p->came_close = 1;
        return FAILED;
      }
      Angle step[3];
      limited_step(m, joint, jacobian, 2, error, step);
      for (uint8_t j = 0; j < 2; ++j) joint[j] = clamp(m, j, wrap(joint[j] + step[j]));
      count_iteration(p);
    }
  }

  // The closed-form 2-link solution for the wrist point at a sum, both branches at once:
  // shoulder = aim -+ offset, elbow = +-elbow. False when the wrist point is out of reach.
  struct two_link_solution {
    Angle aim, offset, elbow;
  };

  static bool solve_two_link(const problem *p, Angle sum, two_link_solution *solution)
  {
    Length offset_reach, offset_height;
    M::wrist_offset(p->model, sum, &offset_reach, &offset_height);
    return M::two_link(p->model, p->reach - offset_reach, p->height - offset_height, &solution->aim,
                       &solution->offset, &solution->elbow);
  }

  // The joints of one branch, clamped onto their ranges; returns how far they overshot
  // the limits in total (0: feasible).
  static Angle branch_joints(const problem *p, Angle sum, const two_link_solution *solution, bool positive_elbow,
                             Angle joint[3])
  {
    const Model *m = p->model;
    joint[0] = wrap(positive_elbow ? solution->aim - solution->offset : solution->aim + solution->offset);
    joint[1] = wrap(positive_elbow ? solution->elbow : -solution->elbow);
    joint[2] = wrap(sum - joint[0] - joint[1]);
    Angle excess = 0;
    for (uint8_t j = 0; j < 3; ++j) {
      if (joint[j] < m->lower[j] - M::limit_slack()) excess += m->lower[j] - joint[j];
      if (joint[j] > m->upper[j] + M::limit_slack()) excess += joint[j] - m->upper[j];
      joint[j] = clamp(m, j, joint[j]);
    }
    return excess;
  }

  static bool preferred_elbow(const problem *p)
  {
    if (p->has_warm) return p->warm[1] >= 0;
    return p->reach >= 0;  // elbow up on either side of the base
  }

  // A seed just outside the limits, clamped, is the best start for the DLS fallback.
  static void note_near_miss(problem *p, const Angle joint[3], Angle excess)
  {
    if (p->has_near_miss && excess >= p->near_miss_excess) return;
    for (uint8_t j = 0; j < 3; ++j) p->near_miss[j] = joint[j];
    p->near_miss_excess = excess;
    p->has_near_miss = 1;
  }

  // Feasible at this sum with either elbow.
  static bool feasible_sum(problem *p, Angle sum)
  {
    two_link_solution solution;
    if (!solve_two_link(p, sum, &solution)) return false;
    Angle joint[3];
    for (uint8_t branch = 0; branch < 2; ++branch) {
      Angle excess = branch_joints(p, sum, &solution, branch == 0, joint);
      if (excess == 0) return true;
      note_near_miss(p, joint, excess);
    }
    return false;
  }

  static bool solve_at_sum(problem *p, Angle sum, Angle joint[3])
  {
    two_link_solution solution;
    if (!solve_two_link(p, sum, &solution)) return false;
    bool elbow = preferred_elbow(p);
    for (uint8_t branch = 0; branch < 2; ++branch, elbow = !elbow) {
      Angle excess = branch_joints(p, sum, &solution, elbow, joint);
      if (excess != 0) {
        note_near_miss(p, joint, excess);
        continue;
      }
      if (refine_at_sum(p, sum, joint, KIN_REFINE_ITERATIONS) == SOLVED) return true;
    }
    return false;
  }

  // From an infeasible sum toward a feasible one, the feasible sum nearest the boundary.
  static Angle bisect_boundary(problem *p, Angle infeasible, Angle feasible)
  {
    for (uint8_t n = 0; n < KIN_PITCH_BISECTIONS; ++n) {
      Angle middle = infeasible + (feasible - infeasible) / 2;
      if (feasible_sum(p, middle)) feasible = middle;
      else infeasible = middle;
    }
    return feasible;
  }

  // Scan outward from the goal sum; the nearest feasible sum on either side wins.
  static bool solve_near_sum(problem *p, Angle joint[3])
  {
    const Model *m = p->model;
    const Angle step = M::pitch_scan_step();
    for (int16_t k = 1;; ++k) {
      bool in_range = false;
      bool found = false;
      Angle best = p->goal_sum;
      Angle best_distance = 0;
      Angle grid_point = p->goal_sum;
      for (int8_t side = 1; side >= -1; side -= 2) {
        Angle offset = step * k * side;
        Angle sum = p->goal_sum + offset;
        if (sum < m->sum_lower - step || sum > m->sum_upper + step) continue;
        in_range = true;
        if (!feasible_sum(p, sum)) continue;
        Angle boundary = bisect_boundary(p, sum - step * side, sum);
        Angle distance = boundary > p->goal_sum ? boundary - p->goal_sum : p->goal_sum - boundary;
        if (!found || distance < best_distance) {
          best = boundary;
          best_distance = distance;
          grid_point = sum;
          found = true;
        }
      }
      if (found) return solve_at_sum(p, best, joint) || solve_at_sum(p, grid_point, joint);
      if (!in_range) return false;
    }
  }

  // Position-only DLS over all three joints, pitch left free.
  static outcome free_dls(problem *p, const Angle start[3], Angle joint[3], uint8_t max_iterations)
  {
    const Model *m = p->model;
    for (uint8_t j = 0; j < 3; ++j) joint[j] = clamp(m, j, wrap(start[j]));
    for (uint8_t n = 0;; ++n) {
      Length position[2];
      Length jacobian[2][3];
      M::chain(m, joint, 3, position, jacobian);
      Length error[2] = {p->reach - position[0], p->height - position[1]};
      if (M::within_tolerance(m, error, 1)) {
        p->tip[0] = position[0];
        p->tip[1] = position[1];
        return SOLVED;
      }
      if (n == max_iterations) {
        if (M::within_tolerance(m, error, 8)) p->came_close = 1;
        return FAILED;
      }
      Angle step[3];
      limited_step(m, joint, jacobian, 3, error, step);
      for (uint8_t j = 0; j < 3; ++j) joint[j] = clamp(m, j, wrap(joint[j] + step[j]));
      count_iteration(p);
    }
  }

  static void restart_seed(const Model *m, uint8_t index, Angle seed[3])
  {
    for (uint8_t j = 0; j < 3; ++j)
      seed[j] = m->lower[j] + (m->upper[j] - m->lower[j]) * (int16_t)kin_restart_fraction(index, j) / 256;
  }

  // DLS from the nearest miss of the pitch scan, the warm pose, then every restart seed;
  // honours a required pitch.
  static bool solve_by_restarts(problem *p, Angle joint[3])
  {
    Angle seed[3];
    for (uint8_t index = 0; index < KIN_RESTARTS + 2; ++index) {
      if (index == 0) {
        if (!p->has_near_miss) continue;
        for (uint8_t j = 0; j < 3; ++j) seed[j] = p->near_miss[j];
      } else if (index == 1) {
        if (!p->has_warm) continue;
        for (uint8_t j = 0; j < 3; ++j) seed[j] = p->warm[j];
      } else {
        restart_seed(p->model, (uint8_t)(index - 2), seed);
      }
      if (p->has_pitch) {
        for (uint8_t j = 0; j < 3; ++j) joint[j] = clamp(p->model, j, wrap(seed[j]));
        if (refine_at_sum(p, p->goal_sum, joint, KIN_RESTART_ITERATIONS) == SOLVED) return true;
      } else if (free_dls(p, seed, joint, KIN_RESTART_ITERATIONS) == SOLVED) {
        return true;
      }
    }
    return false;
  }

  static bool solve(problem *p, Angle joint[3])
  {
    if (solve_at_sum(p, p->goal_sum, joint)) return true;
    if (!p->has_pitch) {
      if (solve_near_sum(p, joint)) return true;
      // Near full stretch the feasible pitches shrink around the one aiming at the
      // target, too narrow for the scan to land on.
      if (solve_at_sum(p, M::aim(p->reach, p->height), joint)) return true;
    }
    return solve_by_restarts(p, joint);
  }

  // Plain robust DLS from one start, no seeding: the paper's method, for comparison.
  static bool solve_dls_only(problem *p, const Angle start[3], uint8_t max_iterations, Angle joint[3])
  {
    return free_dls(p, start, joint, max_iterations) == SOLVED;
  }
};

#endif
