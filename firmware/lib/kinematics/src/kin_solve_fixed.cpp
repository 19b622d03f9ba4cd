// The fixed-point solver: the same algorithm as kin_solve, iterations in integers.
#include "kinematics.h"
#include "kin_internal.h"
#include "kin_math_fixed.h"

kin_status kin_solve_fixed(const kin_geometry *geometry, const kin_target *target, const kin_pose *warm,
                           kin_result *result)
{
  return kin_solve_with<kin_math_fixed>(geometry, target, warm, result);
}
