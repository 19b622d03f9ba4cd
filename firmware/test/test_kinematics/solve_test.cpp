// Inverse kinematics, both solvers: round trips, pitch, warm starts, the singular start.
#include <gtest/gtest.h>

#include "kin_test_support.h"

namespace {

typedef kin_status (*Solver)(const kin_geometry *, const kin_target *, const kin_pose *, kin_result *);

struct SolverCase {
  const char *name;
  Solver solve;
  double error_mm;   // the goal of the issue
  double pitch_deg;  // how closely a requested pitch is met
  double model_mm;   // how far the solver's own forward kinematics (residual) may be off
};

class KinSolve : public ::testing::TestWithParam<SolverCase> {};

void expect_within_limits(const kin_geometry &g, const kin_pose &pose)
{
  EXPECT_GE(pose.base, g.base_min - 1e-3);
  EXPECT_LE(pose.base, g.base_max + 1e-3);
  for (int j = 0; j < KIN_JOINTS; ++j) {
    EXPECT_GE(pose.joint[j], g.joint_min[j] - 1e-3) << "joint " << j;
    EXPECT_LE(pose.joint[j], g.joint_max[j] + 1e-3) << "joint " << j;
  }
}

TEST_P(KinSolve, RoundTripsOfRandomReachableTargets)
{
  const SolverCase &c = GetParam();
  kin_geometry g = default_geometry();
  for_reachable_targets(g, 11, 3000, [&](const kin_pose &truth, kin_target target) {
    kin_result result;
    ASSERT_EQ(c.solve(&g, &target, nullptr, &result), KIN_OK)
        << "pose " << truth.base << " " << truth.joint[0] << " " << truth.joint[1] << " " << truth.joint[2];
    EXPECT_EQ(result.status, KIN_OK);
    double error = tip_error(g, target, result.pose);
    EXPECT_LE(error, c.error_mm);
    EXPECT_NEAR(result.residual, error, c.model_mm);
    EXPECT_LT(angle_apart(result.pitch, pose_pitch(result.pose)), 1e-3);  // the same direction, within one turn
    EXPECT_GE(result.pitch, -180.0f);
    EXPECT_LT(result.pitch, 180.0f);
    expect_within_limits(g, result.pose);
  });
}

TEST_P(KinSolve, RoundTripsWithAnOffsetYawedArm)
{
  const SolverCase &c = GetParam();
  kin_geometry g = default_geometry();
  g.arm_x = 120;
  g.arm_y = -80;
  g.arm_yaw = 135;
  g.base_min = -100;
  g.base_max = 100;
  g.joint_min[0] = -60;
  g.joint_max[2] = 120;
  for_reachable_targets(g, 12, 1000, [&](const kin_pose &, kin_target target) {
    kin_result result;
    ASSERT_EQ(c.solve(&g, &target, nullptr, &result), KIN_OK);
    EXPECT_LE(tip_error(g, target, result.pose), c.error_mm);
    expect_within_limits(g, result.pose);
  });
}

TEST_P(KinSolve, RequestedPitchIsHonoured)
{
  const SolverCase &c = GetParam();
  kin_geometry g = default_geometry();
  for_reachable_targets(g, 13, 1000, [&](const kin_pose &truth, kin_target target) {
    target.has_pitch = 1;
    target.pitch = (float)pose_pitch(truth);
    kin_result result;
    ASSERT_EQ(c.solve(&g, &target, nullptr, &result), KIN_OK);
    EXPECT_LE(tip_error(g, target, result.pose), c.error_mm);
    EXPECT_LT(angle_apart(result.pitch, target.pitch), c.pitch_deg);
    expect_within_limits(g, result.pose);
  });
}

TEST_P(KinSolve, PicksOnTheTableStraightDownByDefault)
{
  // Straight down on the table the default arm works 120..160 mm from the base axis.
  const SolverCase &c = GetParam();
  kin_geometry g = default_geometry();
  for (float reach = 120; reach <= 160; reach += 10) {
    for (float heading = -80; heading <= 80; heading += 40) {
      kin_target target = target_at(reach * cosf(heading * (float)M_PI / 180), reach * sinf(heading * (float)M_PI / 180), 0);
      kin_result result;
      ASSERT_EQ(c.solve(&g, &target, nullptr, &result), KIN_OK) << reach << " " << heading;
      EXPECT_LT(angle_apart(result.pitch, 90), c.pitch_deg) << reach << " " << heading;
      EXPECT_LE(tip_error(g, target, result.pose), c.error_mm);
    }
  }
}

TEST_P(KinSolve, LeaningBackOverTheBaseStillReportsStraightDownAs90)
{
  // Behind the base's range the base turns half a turn and the arm leans back; the pitch
  // it reports must stay within one turn, so a client reads "straight down" as 90.
  const SolverCase &c = GetParam();
  kin_geometry g = default_geometry();
  kin_target target = target_at(-18.1f, -139.0f, 15.0f);
  kin_result result;
  ASSERT_EQ(c.solve(&g, &target, nullptr, &result), KIN_OK);
  EXPECT_LT(result.pose.joint[0], 0.0f) << "expected the lean-back branch";
  EXPECT_GE(result.pitch, -180.0f);
  EXPECT_LT(result.pitch, 180.0f);
  EXPECT_LT(angle_apart(result.pitch, 90), c.pitch_deg);
  EXPECT_LE(tip_error(g, target, result.pose), c.error_mm);
}

TEST_P(KinSolve, OutOfReachDefaultPitchFallsBackToTheClosestReachablePitch)
{
  const SolverCase &c = GetParam();
  kin_geometry g = default_geometry();
  kin_target target = target_at(300, 0, 0);  // pointing down it would need 300 mm of wrist reach
  kin_result result;
  ASSERT_EQ(c.solve(&g, &target, nullptr, &result), KIN_OK);
  EXPECT_LE(tip_error(g, target, result.pose), c.error_mm);
  double achieved = result.pitch;
  EXPECT_GT(angle_apart(achieved, 90), 5);
  // One degree closer to straight down is out of reach: the pitch found is the closest.
  kin_target closer = target;
  closer.has_pitch = 1;
  closer.pitch = (float)(achieved + (achieved < 90 ? 1 : -1));
  kin_result refused;
  EXPECT_NE(c.solve(&g, &closer, nullptr, &refused), KIN_OK) << "achieved pitch " << achieved;
}

TEST_P(KinSolve, NarrowLimitsAreMetOnEveryEdge)
{
  const SolverCase &c = GetParam();
  kin_geometry g = narrow_limits_geometry();
  for_reachable_targets(g, 18, 1000, [&](const kin_pose &truth, kin_target target) {
    kin_result result;
    ASSERT_EQ(c.solve(&g, &target, nullptr, &result), KIN_OK)
        << "pose " << truth.joint[0] << " " << truth.joint[1] << " " << truth.joint[2];
    EXPECT_LE(tip_error(g, target, result.pose), c.error_mm);
    expect_within_limits(g, result.pose);
  });
}

TEST_P(KinSolve, WarmStartKeepsTheElbowBranch)
{
  // A target both elbow branches reach at the same pitch: cold starts take elbow up,
  // a warm start keeps the branch the arm is in.
  const SolverCase &c = GetParam();
  kin_geometry g = default_geometry();
  kin_pose elbow_down = {0, {30, -40, 70}};
  kin_target target = target_of(g, elbow_down);
  target.has_pitch = 1;
  target.pitch = (float)pose_pitch(elbow_down);
  kin_result cold, warm;
  ASSERT_EQ(c.solve(&g, &target, nullptr, &cold), KIN_OK);
  EXPECT_GT(cold.pose.joint[1], 0);
  ASSERT_EQ(c.solve(&g, &target, &elbow_down, &warm), KIN_OK);
  for (int j = 0; j < KIN_JOINTS; ++j) EXPECT_NEAR(warm.pose.joint[j], elbow_down.joint[j], 0.1) << "joint " << j;
  EXPECT_LE(tip_error(g, target, warm.pose), c.error_mm);
}

TEST_P(KinSolve, StraightArmStartIsNoProblem)
{
  // The plain pseudo-inverse from here fails everywhere (J J^T singular).
  const SolverCase &c = GetParam();
  kin_geometry g = default_geometry();
  kin_pose straight = {0, {0, 0, 0}};
  KinRandom random(14);
  for (int n = 0; n < 200; ++n) {
    kin_pose truth = random_pose(g, random);
    kin_target target = target_of(g, truth);
    if (target.z < 0) continue;
    kin_result result;
    ASSERT_EQ(c.solve(&g, &target, &straight, &result), KIN_OK);
    EXPECT_LE(tip_error(g, target, result.pose), c.error_mm);
  }
}

// On the base axis, and within the closed forms' axis radius of it (0.05 mm; the fixed
// point's about 0.04), every base angle is right: the base does not turn toward a tiny offset.
TEST_P(KinSolve, OnAndNearTheBaseAxisTheBaseKeepsItsAngle)
{
  const SolverCase &c = GetParam();
  kin_geometry g = default_geometry();
  for (kin_target target : {target_at(0, 0, 250), target_at(0.02f, 0.015f, 250)}) {
    SCOPED_TRACE(target.x);
    kin_result cold, warm_result;
    ASSERT_EQ(c.solve(&g, &target, nullptr, &cold), KIN_OK);
    EXPECT_EQ(cold.pose.base, 0);
    kin_pose warm = {35, {10, 20, 30}};
    ASSERT_EQ(c.solve(&g, &target, &warm, &warm_result), KIN_OK);
    EXPECT_EQ(warm_result.pose.base, 35);
    EXPECT_LE(tip_error(g, target, warm_result.pose), c.error_mm);
  }
}

INSTANTIATE_TEST_SUITE_P(Solvers, KinSolve,
                         ::testing::Values(SolverCase{"float", kin_solve, 0.1, 0.05, 0.02},
                                           SolverCase{"fixed", kin_solve_fixed, 0.5, 0.2, 0.1}),
                         [](const ::testing::TestParamInfo<SolverCase> &info) { return std::string(info.param.name); });

TEST(KinSolveAgreement, FloatAndFixedAgreeOnTheTable)
{
  kin_geometry g = default_geometry();
  KinRandom random(16);
  for (int n = 0; n < 1000; ++n) {
    double heading = random.uniform(-80, 80) * M_PI / 180, reach = random.uniform(120, 160);
    kin_target target = target_at((float)(reach * cos(heading)), (float)(reach * sin(heading)),
                                  (float)random.uniform(0, 30));
    kin_result a, b;
    ASSERT_EQ(kin_solve(&g, &target, nullptr, &a), KIN_OK);
    ASSERT_EQ(kin_solve_fixed(&g, &target, nullptr, &b), KIN_OK);
    EXPECT_NEAR(a.pose.base, b.pose.base, 0.05);
    for (int j = 0; j < KIN_JOINTS; ++j) EXPECT_NEAR(a.pose.joint[j], b.pose.joint[j], 0.2) << "joint " << j;
    EXPECT_LT(angle_apart(a.pitch, b.pitch), 0.2);
  }
}

TEST(KinSolveAgreement, FloatAndFixedAgreeOnPositionEverywhere)
{
  kin_geometry g = default_geometry();
  for_reachable_targets(g, 17, 1000, [&](const kin_pose &, kin_target target) {
    kin_result a, b;
    ASSERT_EQ(kin_solve(&g, &target, nullptr, &a), KIN_OK);
    ASSERT_EQ(kin_solve_fixed(&g, &target, nullptr, &b), KIN_OK);
    double dx = a.x - b.x, dy = a.y - b.y, dz = a.z - b.z;
    EXPECT_LT(sqrt(dx * dx + dy * dy + dz * dz), 0.6);
  });
}

TEST(KinSolveDls, DampedLeastSquaresAloneLeavesTheSingularStraightArm)
{
  kin_geometry g = default_geometry();
  kin_target target = target_at(200, 50, 100);
  kin_result result;
  ASSERT_EQ(kin_solve_dls(&g, &target, nullptr, 100, &result), KIN_OK);
  EXPECT_LE(tip_error(g, target, result.pose), 0.1);
  EXPECT_GT(result.iterations, 0);
  for (int j = 0; j < KIN_JOINTS; ++j) EXPECT_FALSE(std::isnan(result.pose.joint[j]));
}

TEST(KinSolveFloat, NearTheBaseAxisTheTipAimedAtIsTheAxisPoint)
{
  kin_geometry g = default_geometry();
  kin_target target = target_at(0.02f, 0.015f, 250);
  kin_result result;
  ASSERT_EQ(kin_solve(&g, &target, nullptr, &result), KIN_OK);
  EXPECT_EQ(result.x, g.arm_x);
  EXPECT_EQ(result.y, g.arm_y);
  EXPECT_NEAR(result.residual, 0.025, 1e-4);  // the offset it left out
}

// Damped least squares aims at the target itself however near the axis: aimed at the axis
// point, the straight arm it starts from would see a purely vertical error and, singular
// there, never step. The base faces the offset, turned half a turn when the range wants.
TEST(KinSolveDls, NearTheBaseAxisItFacesTheTrueTarget)
{
  kin_geometry g = default_geometry();
  const kin_pose warm = {35, {10, 20, 30}};
  const struct {
    float x, y, z, base;
  } cases[] = {{0.02f, 0.02f, 400, 45}, {0.024f, -0.010f, 417.3f, -22.62f}, {-0.03f, 0.01f, 380, -18.43f}};
  for (const auto &k : cases) {
    kin_target target = target_at(k.x, k.y, k.z);
    for (const kin_pose *start : {(const kin_pose *)nullptr, &warm}) {
      kin_result result;
      ASSERT_EQ(kin_solve_dls(&g, &target, start, 100, &result), KIN_OK)
          << k.x << " " << k.y << " " << k.z << (start ? " warm" : " cold");
      EXPECT_NEAR(result.pose.base, k.base, 0.01);
      EXPECT_LE(result.residual, 0.03);  // the iteration's tolerance, to the true target
      EXPECT_LE(tip_error(g, target, result.pose), 0.03);
    }
  }
}

// Exactly on the axis the base keeps its angle (atan2 of two zeros would hang on their
// signs), and the straight arm, singular, stays where it is: the paper's weakness.
TEST(KinSolveDls, ExactlyOnTheBaseAxisTheBaseKeepsItsAngle)
{
  kin_geometry g = default_geometry();
  const kin_pose warm = {35, {10, 20, 30}};
  for (float zero : {0.0f, -0.0f}) {
    kin_target target = target_at(zero, zero, 400);
    kin_result result;
    ASSERT_EQ(kin_solve_dls(&g, &target, &warm, 100, &result), KIN_OK) << zero;
    EXPECT_EQ(result.pose.base, 35);
    EXPECT_LE(tip_error(g, target, result.pose), 0.03);
    EXPECT_EQ(kin_solve_dls(&g, &target, nullptr, 100, &result), KIN_NOT_CONVERGED);
    EXPECT_EQ(result.iterations, 100);
  }
}

TEST(KinSolveDls, IterationCapIsRespected)
{
  kin_geometry g = default_geometry();
  kin_target target = target_at(-200, 150, 30);
  kin_result result;
  ASSERT_EQ(kin_solve(&g, &target, nullptr, &result), KIN_OK);  // reachable, but not in two steps
  EXPECT_EQ(kin_solve_dls(&g, &target, nullptr, 2, &result), KIN_NOT_CONVERGED);
  EXPECT_EQ(result.iterations, 2);
}

}  // namespace
