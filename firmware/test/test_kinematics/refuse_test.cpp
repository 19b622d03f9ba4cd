// Targets that must be refused, with the right reason, by both solvers.
#include <gtest/gtest.h>

#include "kin_test_support.h"

namespace {

typedef kin_status (*Solver)(const kin_geometry *, const kin_target *, const kin_pose *, kin_result *);

class KinRefuse : public ::testing::TestWithParam<Solver> {
 protected:
  kin_status solve(const kin_geometry &g, kin_target target)
  {
    kin_result result;
    kin_status status = GetParam()(&g, &target, nullptr, &result);
    EXPECT_EQ(result.status, status);
    return status;
  }
};

TEST_P(KinRefuse, TooFar)
{
  kin_geometry g = default_geometry();
  EXPECT_EQ(solve(g, target_at(400, 0, 70)), KIN_TOO_FAR);
  EXPECT_EQ(solve(g, target_at(0, 0, 70 + 354)), KIN_TOO_FAR);
  EXPECT_EQ(solve(g, target_at(-250, -250, 10)), KIN_TOO_FAR);
}

TEST_P(KinRefuse, TooCloseToTheShoulder)
{
  // With every joint within +-90 deg the chain cannot fold back within ~108 mm of the shoulder.
  kin_geometry g = default_geometry();
  EXPECT_EQ(solve(g, target_at(10, 0, 60)), KIN_TOO_CLOSE);
  EXPECT_EQ(solve(g, target_at(40, 30, 100)), KIN_TOO_CLOSE);
}

TEST_P(KinRefuse, BelowTheTable)
{
  kin_geometry g = default_geometry();
  EXPECT_EQ(solve(g, target_at(150, 0, -0.5f)), KIN_BELOW_TABLE);
  EXPECT_EQ(solve(g, target_at(150, 0, -100)), KIN_BELOW_TABLE);
}

TEST_P(KinRefuse, OutsideTheBaseServoRange)
{
  kin_geometry g = default_geometry();
  g.base_min = -45;
  g.base_max = 45;
  EXPECT_EQ(solve(g, target_at(0, 200, 50)), KIN_BASE_RANGE);
  EXPECT_EQ(solve(g, target_at(-20, -200, 50)), KIN_BASE_RANGE);
}

TEST_P(KinRefuse, BeyondTheChainIsTooFarEvenWhereTheBaseCannotFace)
{
  kin_geometry g = default_geometry();
  g.base_min = -45;
  g.base_max = 45;
  EXPECT_EQ(solve(g, target_at(0, 500, 50)), KIN_TOO_FAR);
  EXPECT_EQ(solve(g, target_at(0, 200, 50)), KIN_BASE_RANGE);
}

TEST_P(KinRefuse, BlockedByTheJointLimits)
{
  // Shoulder held within 10 deg of vertical: 300 mm ahead at shoulder height is within the
  // chain's length, but 300 mm from any elbow position (L2 + L3 = 248).
  kin_geometry g = default_geometry();
  g.joint_min[0] = 0;
  g.joint_max[0] = 10;
  g.base_min = 0;
  g.base_max = 0;
  EXPECT_EQ(solve(g, target_at(300, 0, 70)), KIN_JOINT_LIMITS);
}

TEST_P(KinRefuse, RequestedPitchOutOfReach)
{
  kin_geometry g = default_geometry();
  kin_target target = target_at(330, 0, 0);
  target.has_pitch = 1;
  target.pitch = 90;  // the wrist would have to be 330 mm out, L1 + L2 = 203
  EXPECT_EQ(solve(g, target), KIN_TOO_FAR);
}

TEST_P(KinRefuse, BadInput)
{
  kin_geometry g = default_geometry();
  EXPECT_EQ(solve(g, target_at(NAN, 0, 0)), KIN_BAD_INPUT);
  EXPECT_EQ(solve(g, target_at(0, INFINITY, 0)), KIN_BAD_INPUT);
  kin_target pitched = target_at(150, 0, 0);
  pitched.has_pitch = 1;
  pitched.pitch = NAN;
  EXPECT_EQ(solve(g, pitched), KIN_BAD_INPUT);
  kin_geometry broken = g;
  broken.L2 = -1;
  EXPECT_EQ(solve(broken, target_at(150, 0, 0)), KIN_BAD_INPUT);
  broken = g;
  broken.joint_min[1] = 50;
  broken.joint_max[1] = 40;
  EXPECT_EQ(solve(broken, target_at(150, 0, 0)), KIN_BAD_INPUT);
}

TEST_P(KinRefuse, RandomUnreachableTargetsNeverSucceed)
{
  kin_geometry g = default_geometry();
  KinRandom random(21);
  for (int n = 0; n < 2000; ++n) {
    double heading = random.uniform(-M_PI, M_PI);
    double distance = n % 2 ? random.uniform(354, 600) : random.uniform(0, 100);  // far, or in the hole
    double elevation = random.uniform(0, M_PI / 2);
    kin_target target = target_at((float)(distance * cos(elevation) * cos(heading)),
                                  (float)(distance * cos(elevation) * sin(heading)),
                                  (float)(g.base_h + distance * sin(elevation)));
    EXPECT_NE(solve(g, target), KIN_OK) << target.x << " " << target.y << " " << target.z;
  }
}

INSTANTIATE_TEST_SUITE_P(Solvers, KinRefuse, ::testing::Values(kin_solve, kin_solve_fixed),
                         [](const ::testing::TestParamInfo<Solver> &info) {
                           return std::string(info.param == kin_solve ? "float" : "fixed");
                         });

}  // namespace
