// The planar 3-link solver, written once for any number type.
//
// Closed form first, iterations only to polish:
//   1. the 2-link solution for the wrist point at the goal sum (pitch + 90 deg), both
//      elbow branches, refined by a few damped-least-squares iterations on the wrist;
//   2. without a requested pitch, when the goal sum fails: the sum moved onto the nearer
//      end of the interval the wrist's distance allows (closed form), then as in 1;
//   3. when a joint limit still fails there: the feasible sums nearest the goal lie where
//      some joint sits at a limit, and pinning one joint leaves a 2-link problem in closed
//      form, so every boundary sum is a candidate, tried nearest first.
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
#define KIN_BOUNDARY_SUMS 14  // 2 solutions each: 3 joints x 2 limits, and the straight elbow

#ifdef KIN_COUNT_FALLBACKS
extern long kin_fallbacks;
#endif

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
  // the limits in total, not counting overshoots within `slack` (0: feasible).
  static Angle branch_joints(const problem *p, Angle sum, const two_link_solution *solution, bool positive_elbow,
                             Angle slack, Angle joint[3])
  {
    const Model *m = p->model;
    joint[0] = wrap(positive_elbow ? solution->aim - solution->offset : solution->aim + solution->offset);
    joint[1] = wrap(positive_elbow ? solution->elbow : -solution->elbow);
    joint[2] = wrap(sum - joint[0] - joint[1]);
    Angle excess = 0;
    for (uint8_t j = 0; j < 3; ++j) {
      if (joint[j] < m->lower[j] - slack) excess += m->lower[j] - joint[j];
      if (joint[j] > m->upper[j] + slack) excess += joint[j] - m->upper[j];
      joint[j] = clamp(m, j, joint[j]);
    }
    return excess;
  }

  static bool preferred_elbow(const problem *p)
  {
    if (p->has_warm) return p->warm[1] >= 0;
    return p->reach >= 0;  // elbow up on either side of the base
  }

  // Both branches at a sum, the preferred elbow first. A branch within `slack` of its
  // limits is clamped onto them and left to the refinement to prove or refute.
  static bool solve_at_sum(problem *p, Angle sum, Angle joint[3], Angle slack = M::limit_slack())
  {
    two_link_solution solution;
    if (!solve_two_link(p, sum, &solution)) return false;
    bool elbow = preferred_elbow(p);
    for (uint8_t branch = 0; branch < 2; ++branch, elbow = !elbow) {
      Angle excess = branch_joints(p, sum, &solution, elbow, slack, joint);
      if (excess != 0) continue;
      if (refine_at_sum(p, sum, joint, KIN_REFINE_ITERATIONS) == SOLVED) return true;
    }
    return false;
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

  // The default pitch out of reach: the distance from the wrist point to the shoulder
  // depends on the sum only through its angle delta to the target's direction, so the sums
  // within the elbow's reach are |delta| in [near, far], two arcs bounded in closed form.
  // The goal moves onto the nearer end; false when the distance was not what failed.
  static bool clamp_to_reach(const problem *p, Angle *sum)
  {
    const Model *m = p->model;
    Length distance = M::distance(p->reach, p->height);
    Angle aim = M::aim(p->reach, p->height);
    Angle delta = wrap(p->goal_sum - aim);
    bool negative = delta < 0;
    Angle size = negative ? -delta : delta;
    Angle far = M::pitch_bound(m, distance, m->wrist_far_squared);
    if (far < 0) return false;
    if (size > far) {
      size = far - M::limit_slack();
    } else {
      Angle near = M::pitch_bound(m, distance, m->wrist_near_squared);
      if (size >= near) return false;
      size = near + M::limit_slack();
      if (size > far) return false;
    }
    if (size < 0) size = 0;
    *sum = aim + (negative ? -size : size);
    return true;
  }

  struct boundary_sums {
    Angle sum[KIN_BOUNDARY_SUMS];
    uint8_t count;
  };

  static void add_pair(boundary_sums *b, Angle middle, Angle spread)
  {
    b->sum[b->count++] = wrap(middle + spread);
    b->sum[b->count++] = wrap(middle - spread);
  }

  // Every sum at which one joint sits at one of its limits (or the elbow is as straight
  // as it gets) and the tip on the target.
  static void find_boundary_sums(const problem *p, boundary_sums *b)
  {
    const Model *m = p->model;
    const Length distance = M::distance(p->reach, p->height);
    const Angle aim = M::aim(p->reach, p->height);
    b->count = 0;
    Angle spread = M::pitch_bound(m, distance, m->wrist_far_squared);
    if (spread >= 0) add_pair(b, aim, spread);
    for (uint8_t side = 0; side < 2; ++side) {
      // Shoulder pinned: the elbow point is fixed, links 2 and 3 reach from it.
      Angle pinned = side ? m->upper[0] : m->lower[0];
      Length elbow_reach, elbow_height;
      M::polar(m->link[0], pinned, &elbow_reach, &elbow_height);
      Angle two_aim, offset, bend;
      if (M::two_link_lengths(m->link[1], m->link[2], p->reach - elbow_reach, p->height - elbow_height, &two_aim,
                              &offset, &bend))
        add_pair(b, two_aim, bend - offset);  // sum = link 2's direction + wrist, either branch
      // Elbow pinned: the wrist's distance is fixed, and with it |sum - aim|.
      pinned = side ? m->upper[1] : m->lower[1];
      spread = M::pitch_bound(m, distance, M::elbow_distance_squared(m, pinned));
      if (spread >= 0) add_pair(b, aim, spread);
      // Wrist pinned: links 2 and 3 are one rigid link from the elbow to the tip.
      pinned = side ? m->upper[2] : m->lower[2];
      Length rigid_across, rigid_along;
      M::polar(m->link[2], pinned, &rigid_across, &rigid_along);
      rigid_along += m->link[1];
      const Angle rigid_turn = M::aim(rigid_across, rigid_along);
      if (M::two_link_lengths(m->link[0], M::distance(rigid_across, rigid_along), p->reach, p->height, &two_aim,
                              &offset, &bend))
        add_pair(b, wrap(two_aim + pinned - rigid_turn), bend - offset);
    }
  }

  static Angle apart(Angle a, Angle b)
  {
    Angle difference = wrap(a - b);
    return difference < 0 ? -difference : difference;
  }

  // The boundary sums nearest the goal first; the first that solves is the closest
  // feasible pitch. Near full stretch a boundary sum's rounding moves the joints by
  // tenths of a degree, hence the wider slack there.
  static bool solve_at_nearest_boundary(problem *p, Angle joint[3])
  {
    boundary_sums b;
    find_boundary_sums(p, &b);
    while (b.count > 0) {
      uint8_t nearest = 0;
      for (uint8_t k = 1; k < b.count; ++k)
        if (apart(b.sum[k], p->goal_sum) < apart(b.sum[nearest], p->goal_sum)) nearest = k;
      const Angle sum = b.sum[nearest];
      b.sum[nearest] = b.sum[--b.count];
      if (solve_at_sum(p, sum, joint, M::boundary_slack())) return true;
    }
    return false;
  }

  static bool solve(problem *p, Angle joint[3])
  {
    if (solve_at_sum(p, p->goal_sum, joint)) return true;
    if (p->has_pitch) return false;
    Angle clamped;
    if (clamp_to_reach(p, &clamped) && solve_at_sum(p, clamped, joint)) return true;
#ifdef KIN_COUNT_FALLBACKS
    ++kin_fallbacks;
#endif
    return solve_at_nearest_boundary(p, joint);
  }

  // Plain robust DLS from one start, no seeding: the paper's method, for comparison.
  static bool solve_dls_only(problem *p, const Angle start[3], uint8_t max_iterations, Angle joint[3])
  {
    return free_dls(p, start, joint, max_iterations) == SOLVED;
  }
};

#endif
