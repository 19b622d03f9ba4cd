// kin_solve_with(KIN_SOLVER_JACOBIAN, ...) and kin_line_step: kin_jacobian.h's algorithm
// with the float policy of kin_jacobian_float.h, or in a build with KIN_FIXED=1
// (tools/build-firmware --ik fixed) its fixed-point instance (kin_jacobian_fixed.h), which
// links no float trigonometry.
//
// On the AVR every float operation is a call with its operands loaded and stored around
// it, so the code is written as kinematics.cpp is: loops, one routine for each thing.
#ifdef __AVR__
#pragma GCC optimize("no-move-loop-invariants,no-tree-sink,no-tree-loop-optimize")
#endif

#include "kinematics.h"
#include "kin_internal.h"
#include "kin_jacobian_fixed.h"
#include "kin_jacobian_float.h"

kin_status kin_solve_with(kin_solver solver, const kin_geometry *geometry, const kin_target *target,
                          const kin_pose *warm, kin_result *result)
{
  if (solver == KIN_SOLVER_JACOBIAN)
    return KIN_FIXED ? kin_fixed_jacobian_solve(geometry, target, warm, result)
                     : kin_float_jacobian::point(geometry, target, warm, result);
  return kin_closed_solve(geometry, target, warm, result);
}

kin_status kin_move_from(kin_solver solver, const kin_geometry *geometry, const kin_target *target,
                         const kin_pose *now, kin_pose *pose)
{
  if (!now) return KIN_BAD_INPUT;
  if (solver == KIN_SOLVER_JACOBIAN)
    return KIN_FIXED ? kin_fixed_jacobian_move(geometry, target, now, pose)
                     : kin_float_jacobian::move(geometry, target, now, pose);
  kin_result result;
  const kin_status status = kin_closed_solve(geometry, target, now, &result);
  if (status == KIN_OK) *pose = result.pose;
  return status;
}

kin_status kin_line_step(const kin_geometry *geometry, const kin_pose *now, const kin_tip *point, kin_pose *next)
{
  return KIN_FIXED ? kin_fixed_line_step(geometry, now, point, next) : kin_float_jacobian::line(geometry, now, point, next);
}
