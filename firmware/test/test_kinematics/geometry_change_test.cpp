// The fixed-point solver keeps the last geometry it converted: one changed in place, or
// alternated with another, must be solved with its own values every time.
#include <gtest/gtest.h>

#include "kin_test_support.h"

namespace {

kin_status solve_fixed(const kin_geometry &g, const kin_target &target, kin_result *result)
{
  return kin_solve_fixed(&g, &target, 0, result);
}

TEST(KinGeometryChange, ChangedInPlaceIsSolvedWithTheNewValues)
{
  kin_geometry g = default_geometry();
  kin_geometry longer = g;
  longer.L3 = 170.0f;
  longer.base_h = 60.0f;
  longer.joint_max[2] = 70.0f;
  int checked = 0;
  for_reachable_targets(longer, 41, 200, [&](const kin_pose &, const kin_target &target) {
    kin_result result;
    g = default_geometry();
    solve_fixed(g, target, &result);  // the default geometry converted and kept
    g = longer;                       // the same object now holds other links and limits
    ASSERT_EQ(solve_fixed(g, target, &result), KIN_OK) << target.x << " " << target.y << " " << target.z;
    EXPECT_LE(tip_error(longer, target, result.pose), 0.5);
    EXPECT_LE(result.pose.joint[2], 70.0f + 1e-3f);
    ++checked;
  });
  EXPECT_EQ(checked, 200);
}

TEST(KinGeometryChange, BrokenAfterGoodIsRefusedAndGoodAgainSolves)
{
  kin_geometry g = default_geometry();
  kin_result result;
  const kin_target target = target_at(200, 40, 30);
  ASSERT_EQ(solve_fixed(g, target, &result), KIN_OK);
  kin_geometry broken = g;
  broken.joint_min[2] = 60;
  broken.joint_max[2] = 50;
  EXPECT_EQ(solve_fixed(broken, target, &result), KIN_BAD_INPUT);
  g.L2 = NAN;
  EXPECT_EQ(solve_fixed(g, target, &result), KIN_BAD_INPUT);
  g = default_geometry();
  ASSERT_EQ(solve_fixed(g, target, &result), KIN_OK);
  EXPECT_LE(tip_error(g, target, result.pose), 0.5);
}

TEST(KinGeometryChange, MovedBaseShiftsTheSolution)
{
  kin_geometry here = default_geometry(), moved = default_geometry();
  moved.arm_x = 30.0f;
  moved.arm_y = -20.0f;
  moved.arm_yaw = 15.0f;
  kin_target target = target_at(200, 40, 30);
  kin_result at_here, at_moved;
  ASSERT_EQ(solve_fixed(here, target, &at_here), KIN_OK);
  ASSERT_EQ(solve_fixed(moved, target, &at_moved), KIN_OK);
  EXPECT_LE(tip_error(moved, target, at_moved.pose), 0.5);
  EXPECT_GT(fabs(at_here.pose.base - at_moved.pose.base), 1.0);
  ASSERT_EQ(solve_fixed(here, target, &at_moved), KIN_OK);
  EXPECT_EQ(at_moved.pose.base, at_here.pose.base);
  EXPECT_EQ(at_moved.pose.joint[0], at_here.pose.joint[0]);
}

}  // namespace
