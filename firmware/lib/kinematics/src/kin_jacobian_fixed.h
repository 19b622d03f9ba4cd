// The Jacobian solvers in fixed point: kin_jacobian.h's algorithm with the contracts of
// kin_solve_with(KIN_SOLVER_JACOBIAN, ...) and kin_line_step, the arithmetic in integers
// (kin_math_fixed.h, kin_trig.h); floats only at the interface. A build with KIN_FIXED=1
// dispatches those two to these.
// Internal header: included by the kinematics sources and their tests only.
#ifndef HUEPICK_KIN_JACOBIAN_FIXED_H
#define HUEPICK_KIN_JACOBIAN_FIXED_H

#include "kinematics.h"

#ifndef KIN_FIXED_JACOBIAN_TOLERANCE_MM
#define KIN_FIXED_JACOBIAN_TOLERANCE_MM 0.01f  // the point solver converges this close to the target
#endif
#ifndef KIN_FIXED_LINE_TOLERANCE_MM
#define KIN_FIXED_LINE_TOLERANCE_MM 0.01f      // a line frame ends this close to its point
#endif
// The solvers converge by their table chain (Q15 sines, Q20 positions), which lies within
// this of the float forward kinematics.
#define KIN_FIXED_CHAIN_MM 0.05f

// kin_solve_with(KIN_SOLVER_JACOBIAN, ...) in fixed point: the damped pseudo-inverse
// iteration from `warm` (NULL: cold starts, elbows bent 90, 60 and 30 deg leaning forward
// and back), pitch given (the wrist point by shoulder and elbow, the wrist completing the
// joint sum) or free (the tip by all three); the base by atan2, joints held within their
// limits. A target it cannot reach is refused with kin_solve_fixed's reason.
kin_status kin_fixed_jacobian_solve(const kin_geometry *geometry, const kin_target *target, const kin_pose *warm,
                                    kin_result *result);

// kin_move_from(KIN_SOLVER_JACOBIAN, ...) in fixed point: kin_fixed_jacobian_solve's pose
// from `now`.
kin_status kin_fixed_jacobian_move(const kin_geometry *geometry, const kin_target *target, const kin_pose *now,
                                   kin_pose *pose);

// One frame of straight-line motion in fixed point: from `now` onto the line's `point`
// (pitch given) by damped Newton steps, within KIN_FIXED_LINE_TOLERANCE_MM by the table
// chain. Strict as kin_line_step: an iterate past a joint limit is clamped and held, a
// point the wrist meets only past its limit, or only with the elbow on its other side,
// fails KIN_JOINT_LIMITS; a point out of reach gets kin_solve_fixed's reason, else a base
// turn beyond KIN_JACOBIAN_MAX_BASE_STEP_DEG fails KIN_BASE_RANGE, or KIN_NOT_CONVERGED. On
// any failure *next == *now.
kin_status kin_fixed_line_step(const kin_geometry *geometry, const kin_pose *now, const kin_tip *point,
                               kin_pose *next);

// kin_tip_of in fixed point (kin_solve_fixed.cpp): the same table trigonometry as these
// solvers, within 0.05 mm of the float one, and no float trigonometry to link. NaN in every
// field for a geometry or pose kin_solve_fixed would refuse as bad input.
void kin_fixed_tip_of(const kin_geometry *geometry, const kin_pose *pose, kin_tip *tip);

#endif
