// The fixed-point Jacobian solvers against the float ones and the closed forms: agreement on
// a grid of targets, warm and cold convergence, refusals with the closed form's reasons,
// joint limits, and a line followed frame by frame.
#include <gtest/gtest.h>
#include <math.h>
#include <string.h>

#include "../test_kinematics/kin_test_support.h"
#include "kin_jacobian_fixed.h"

namespace {

// A pose the solvers' table chain puts within their tolerance of a target is within this of
// it by the float forward kinematics.
const double kFixedTipMm = KIN_FIXED_JACOBIAN_TOLERANCE_MM + KIN_FIXED_CHAIN_MM;
static_assert(KIN_FIXED_LINE_TOLERANCE_MM <= KIN_FIXED_JACOBIAN_TOLERANCE_MM, "a line frame within kFixedTipMm too");
const double kPitchDeg = 0.01;
// Both iterations stop within 0.02 mm of the wrist point, which near the straight elbow
// leaves the joints this far apart.
const double kJointDeg = 0.2;

kin_target target_with_pitch(float x, float y, float z, float pitch)
{
  kin_target t = target_at(x, y, z);
  t.pitch = pitch;
  t.has_pitch = 1;
  return t;
}

kin_tip tip_of(const kin_geometry &g, const kin_pose &pose)
{
  kin_tip tip;
  kin_tip_of(&g, &pose, &tip);
  return tip;
}

double tip_apart(const kin_tip &a, const kin_tip &b)
{
  return sqrt((a.x - b.x) * (a.x - b.x) + (a.y - b.y) * (a.y - b.y) + (a.z - b.z) * (a.z - b.z));
}

// Base and joints each within its range, up to the binary angles' rounding back to degrees.
::testing::AssertionResult within_limits(const kin_geometry &g, const kin_pose &pose)
{
  static_assert(sizeof(kin_pose) == (1 + KIN_JOINTS) * sizeof(float), "kin_pose: base, then the joints");
  const float *angle = &pose.base;
  for (int k = 0; k <= KIN_JOINTS; ++k) {
    const float low = k ? g.joint_min[k - 1] : g.base_min, high = k ? g.joint_max[k - 1] : g.base_max;
    if (angle[k] < low - 1e-3f || angle[k] > high + 1e-3f)
      return ::testing::AssertionFailure() << "angle " << k << " = " << angle[k] << " outside [" << low << ", "
                                           << high << "]";
  }
  return ::testing::AssertionSuccess();
}

bool same_pose(const kin_pose &a, const kin_pose &b) { return memcmp(&a, &b, sizeof(a)) == 0; }

kin_pose pose_of(float base, float shoulder, float elbow, float wrist)
{
  kin_pose pose;
  pose.base = base;
  pose.joint[0] = shoulder;
  pose.joint[1] = elbow;
  pose.joint[2] = wrist;
  return pose;
}

// A converged result is what it says: its pose reaches the target (float forward
// kinematics), its reported tip is that pose's, and it keeps the requested pitch.
void expect_reaches(const kin_geometry &g, const kin_target &t, const kin_result &r)
{
  EXPECT_LT(tip_error(g, t, r.pose), kFixedTipMm) << t.x << " " << t.y << " " << t.z;
  const kin_tip tip = tip_of(g, r.pose);
  EXPECT_NEAR(r.x, tip.x, kFixedTipMm);
  EXPECT_NEAR(r.y, tip.y, kFixedTipMm);
  EXPECT_NEAR(r.z, tip.z, kFixedTipMm);
  EXPECT_LT(angle_apart(r.pitch, tip.pitch), kPitchDeg);
  EXPECT_LT(r.residual, 0.05);
  if (t.has_pitch) {
    EXPECT_LT(angle_apart(r.pitch, t.pitch), kPitchDeg);
  }
  EXPECT_TRUE(within_limits(g, r.pose));
}

// Over a grid of targets from one warm pose, pitch given and free: every success reaches
// its target, every refusal is the fixed closed form's, and the float Jacobian and the fixed
// one converge on the same targets but for a few.
TEST(FixedJacobianSolve, AgreesWithTheFloatSolversOnAGrid)
{
  const kin_geometry g = default_geometry();
  const kin_pose warm = pose_of(0, 20, 60, 60);
  int targets = 0, solved = 0, disagree = 0;
  for (int has_pitch = 0; has_pitch < 2; ++has_pitch)
    for (float x = -50; x <= 350; x += 50)
      for (float y = -300; y <= 300; y += 75)
        for (float z = 0; z <= 300; z += 60) {
          kin_target t = target_with_pitch(x, y, z, 90);
          t.has_pitch = (uint8_t)has_pitch;
          kin_result fixed, floating, closed;
          const kin_status status = kin_fixed_jacobian_solve(&g, &t, &warm, &fixed);
          const kin_status float_status = kin_solve_with(KIN_SOLVER_JACOBIAN, &g, &t, &warm, &floating);
          const kin_status closed_status = kin_solve_fixed(&g, &t, &warm, &closed);
          ++targets;
          EXPECT_EQ(status, fixed.status);
          if (status == KIN_OK) {
            ++solved;
            expect_reaches(g, t, fixed);
            EXPECT_EQ(closed_status, KIN_OK) << "the closed form finds no pose for " << x << " " << y << " " << z;
          } else if (closed_status != KIN_OK) {
            EXPECT_EQ(status, closed_status) << x << " " << y << " " << z;
          } else {
            EXPECT_EQ(status, KIN_NOT_CONVERGED);
          }
          if ((status == KIN_OK) != (float_status == KIN_OK)) ++disagree;
          if (status == KIN_OK && float_status == KIN_OK && has_pitch) {
            for (int j = 0; j < KIN_JOINTS; ++j) EXPECT_NEAR(fixed.pose.joint[j], floating.pose.joint[j], kJointDeg);
          }
        }
  EXPECT_GT(solved, targets / 4);
  EXPECT_LE(disagree, targets / 50) << "of " << targets;
}

// From a pose a few degrees off the answer, the iteration converges in a few steps.
TEST(FixedJacobianSolve, ConvergesWarmInAFewSteps)
{
  const kin_geometry g = default_geometry();
  KinRandom random(7);
  int tried = 0;
  for_reachable_targets(g, 11, 300, [&](const kin_pose &truth, kin_target t) {
    kin_pose warm = truth;
    for (int j = 0; j < KIN_JOINTS; ++j) warm.joint[j] += (float)random.uniform(-3, 3);
    warm.base += (float)random.uniform(-3, 3);
    t.has_pitch = 1;
    t.pitch = (float)(pose_pitch(truth));
    t.pitch = (float)remainder(t.pitch, 360.0);
    kin_result r;
    // Away from the limits and the straight elbow, where a nudge stays inside them.
    for (int j = 0; j < KIN_JOINTS; ++j)
      if (fabs(truth.joint[j]) > 85 || (j == 1 && fabs(truth.joint[1]) < 10)) return;
    ++tried;
    ASSERT_EQ(kin_fixed_jacobian_solve(&g, &t, &warm, &r), KIN_OK) << truth.joint[0] << " " << truth.joint[1];
    EXPECT_LE(r.iterations, 8);
    expect_reaches(g, t, r);
    for (int j = 0; j < KIN_JOINTS; ++j) EXPECT_NEAR(r.pose.joint[j], truth.joint[j], kJointDeg);
  });
  EXPECT_GT(tried, 100);
}

// Cold (no warm pose), pitch free: the seeds find a pose for nearly every reachable target.
TEST(FixedJacobianSolve, ConvergesColdFromItsSeeds)
{
  const kin_geometry g = default_geometry();
  int tried = 0, solved = 0;
  for_reachable_targets(g, 5, 300, [&](const kin_pose &, const kin_target &t) {
    kin_result r;
    ++tried;
    if (kin_fixed_jacobian_solve(&g, &t, nullptr, &r) != KIN_OK) return;
    ++solved;
    expect_reaches(g, t, r);
  });
  EXPECT_GE(solved, tried * 95 / 100);
}

// Narrow limits: every pose it returns stays within them.
TEST(FixedJacobianSolve, KeepsTheJointLimits)
{
  const kin_geometry g = narrow_limits_geometry();
  const kin_pose warm = pose_of(0, 40, 70, -30);
  int solved = 0;
  for_reachable_targets(g, 3, 300, [&](const kin_pose &, const kin_target &t) {
    kin_result r;
    if (kin_fixed_jacobian_solve(&g, &t, &warm, &r) != KIN_OK) return;
    ++solved;
    expect_reaches(g, t, r);
  });
  EXPECT_GT(solved, 150);
}

// Unreachable targets are refused with the closed form's reason and a zero pose.
TEST(FixedJacobianSolve, RefusesWithTheClosedFormsReason)
{
  kin_geometry g = default_geometry();
  const kin_pose warm = pose_of(0, 20, 60, 60);
  const kin_target refused[] = {
      target_at(500, 0, 70),                  // too far
      target_at(150, 0, -1),                  // below the table
      target_with_pitch(300, 0, 70, 90),      // too far for its pitch
      target_with_pitch(20, 0, 70, 0),        // the wrist point inside the inner hole
      target_at(NAN, 0, 70),                  // bad input
  };
  const kin_status reasons[] = {KIN_TOO_FAR, KIN_BELOW_TABLE, KIN_TOO_FAR, KIN_TOO_CLOSE, KIN_BAD_INPUT};
  for (size_t k = 0; k < sizeof(refused) / sizeof(refused[0]); ++k) {
    kin_result r, closed;
    const kin_status status = kin_fixed_jacobian_solve(&g, &refused[k], &warm, &r);
    EXPECT_EQ(status, reasons[k]) << "target " << k;
    EXPECT_EQ(status, kin_solve_fixed(&g, &refused[k], &warm, &closed)) << "target " << k;
    EXPECT_EQ(r.status, status);
    EXPECT_EQ(r.pose.base, 0);
    for (int j = 0; j < KIN_JOINTS; ++j) EXPECT_EQ(r.pose.joint[j], 0);
  }
  g.base_min = -30;
  g.base_max = 30;
  kin_result r;
  EXPECT_EQ(kin_fixed_jacobian_solve(&g, &refused[0], &warm, &r), KIN_TOO_FAR);
  const kin_target behind = target_at(0, 200, 100);
  EXPECT_EQ(kin_fixed_jacobian_solve(&g, &behind, &warm, &r), KIN_BASE_RANGE);
}

// A straight line followed frame by frame: every frame's pose is on its line point (float
// forward kinematics), keeps the pitch and the elbow's side, and the last one ends on the goal.
TEST(FixedLineStep, FollowsALineFrameByFrame)
{
  const kin_geometry g = default_geometry();
  const kin_pose from[] = {pose_of(0, 20, 60, 10), pose_of(-30, 10, 70, 80), pose_of(20, 40, 50, 60),
                           pose_of(45, 0, 80, 20), pose_of(-60, 30, 30, 85)};
  const kin_pose to[] = {pose_of(30, 30, 70, 40), pose_of(20, 30, 60, 70), pose_of(-20, 20, 80, 70),
                         pose_of(-10, 40, 40, 50), pose_of(-10, 10, 80, 60)};
  for (size_t line = 0; line < sizeof(from) / sizeof(from[0]); ++line) {
    const kin_tip start = tip_of(g, from[line]), goal = tip_of(g, to[line]);
    kin_pose now = from[line];
    const int frames = 100;
    double worst = 0;
    for (int k = 1; k <= frames; ++k) {
      const float share = (float)k / frames;
      kin_tip point;
      point.x = start.x + (goal.x - start.x) * share;
      point.y = start.y + (goal.y - start.y) * share;
      point.z = start.z + (goal.z - start.z) * share;
      point.pitch = start.pitch + (goal.pitch - start.pitch) * share;
      kin_pose next;
      ASSERT_EQ(kin_fixed_line_step(&g, &now, &point, &next), KIN_OK) << "line " << line << " frame " << k;
      const kin_tip reached = tip_of(g, next);
      worst = fmax(worst, tip_apart(reached, point));
      EXPECT_LT(angle_apart(reached.pitch, point.pitch), kPitchDeg) << "frame " << k;
      EXPECT_TRUE(within_limits(g, next));
      EXPECT_EQ(next.joint[1] >= 0, now.joint[1] >= 0) << "frame " << k;
      now = next;
    }
    EXPECT_LT(worst, kFixedTipMm) << "line " << line;
    EXPECT_LT(tip_apart(tip_of(g, now), goal), kFixedTipMm) << "line " << line;
  }
}

// Strict: a point past a joint limit, a base turn beyond the bound, an unreachable point and
// bad input each fail with their reason and leave the pose as it was; a point out of reach
// is told by the closed form first, however far the base would turn.
TEST(FixedLineStep, FailsStrictlyWithoutMoving)
{
  kin_geometry g = default_geometry();
  g.joint_max[2] = 12;
  const kin_pose now = pose_of(0, 20, 60, 10);
  const kin_tip start = tip_of(g, now);
  // The same arm turned 60 deg: a point within reach and the limits, but too far round.
  const kin_tip turned = tip_of(g, pose_of(60, 20, 60, 10));
  struct Case {
    kin_tip point;
    kin_status status;
  };
  const Case cases[] = {
      {{start.x, start.y, start.z, start.pitch + 5}, KIN_JOINT_LIMITS},  // the wrist past its 12 deg
      {turned, KIN_BASE_RANGE},
      {{0, 200, start.z, start.pitch}, KIN_JOINT_LIMITS},  // 90 deg round, and the wrist past its 12 deg
      {{600, 0, 70, 0}, KIN_TOO_FAR},
      {{start.x, start.y, -5, start.pitch}, KIN_BELOW_TABLE},
      {{NAN, 0, 70, 0}, KIN_BAD_INPUT},
  };
  for (const Case &c : cases) {
    kin_pose next = pose_of(1, 2, 3, 4);
    EXPECT_EQ(kin_fixed_line_step(&g, &now, &c.point, &next), c.status) << c.point.x << " " << c.point.pitch;
    EXPECT_TRUE(same_pose(next, now));
  }
  kin_pose next;
  EXPECT_EQ(kin_fixed_line_step(&g, &now, nullptr, &next), KIN_BAD_INPUT);
}

// A pick's descent at (120, 80) starts with the wrist on its limit (the reachable pitch
// nearest straight down) and turns the pitch toward 90 on the way down: every pose of the
// line is within the limits, though a Newton iterate toward the first point crosses the
// wrist's. Each frame is made, within the limits, and the line ends on its goal.
TEST(FixedLineStep, AStepFromAJointOnItsLimitIsMadeWhereTheLineStaysWithin)
{
  const kin_geometry g = default_geometry();
  const kin_target start = target_with_pitch(120, 80, 60, 72.9984f);
  kin_result solved;
  ASSERT_EQ(kin_solve_fixed(&g, &start, nullptr, &solved), KIN_OK);
  kin_pose pose = solved.pose;
  ASSERT_NEAR(pose.joint[2], g.joint_max[2], 0.01);
  const float goal_z = 15, goal_pitch = 89.7586f;
  const int frames = 7;
  for (int k = 1; k <= frames; ++k) {
    const float share = (float)k / frames;
    const kin_tip point = {120, 80, start.z + (goal_z - start.z) * share, start.pitch + (goal_pitch - start.pitch) * share};
    kin_pose next;
    ASSERT_EQ(kin_fixed_line_step(&g, &pose, &point, &next), KIN_OK) << "frame " << k;
    EXPECT_TRUE(within_limits(g, next));
    const kin_tip at = tip_of(g, next);
    EXPECT_LT(tip_apart(at, point), kFixedTipMm) << "frame " << k;
    EXPECT_LT(angle_apart(at.pitch, point.pitch), kPitchDeg) << "frame " << k;
    pose = next;
  }
}

// Near the straight elbow, where the other side's pose is as near: a frame either keeps the
// elbow's side or fails without moving.
TEST(FixedLineStep, KeepsTheElbowsSide)
{
  const kin_geometry g = default_geometry();
  int kept = 0;
  for (float elbow = 2; elbow <= 6; elbow += 1) {
    const kin_pose now = pose_of(0, 30, elbow, 0);
    for (float other = -6; other <= -2; other += 1) {
      const kin_tip point = tip_of(g, pose_of(0, 30, other, 0));
      kin_pose next;
      if (kin_fixed_line_step(&g, &now, &point, &next) == KIN_OK) {
        ++kept;
        EXPECT_GE(next.joint[1], -1.0) << elbow << " " << other;
        EXPECT_LT(tip_apart(tip_of(g, next), point), kFixedTipMm);
      } else {
        EXPECT_TRUE(same_pose(next, now));
      }
    }
  }
  EXPECT_GT(kept, 0);
}

// The fixed forward kinematics agrees with the float one within the table trigonometry's
// error and its 1/32 mm rounding of reach and height (here with the base's direction too),
// pitch included, over random poses of an arm placed off the origin and turned.
TEST(FixedTipOf, AgreesWithTheFloatForwardKinematics)
{
  const double kForwardMm = 0.08;
  kin_geometry g = default_geometry();
  g.arm_x = 40;
  g.arm_y = -25;
  g.arm_yaw = 30;
  KinRandom random(41);
  for (int k = 0; k < 500; ++k) {
    const kin_pose pose = random_pose(g, random);
    kin_tip fixed;
    kin_fixed_tip_of(&g, &pose, &fixed);
    const kin_tip floating = tip_of(g, pose);
    EXPECT_LT(tip_apart(fixed, floating), kForwardMm) << pose.base << " " << pose.joint[0];
    EXPECT_LT(angle_apart(fixed.pitch, floating.pitch), kPitchDeg);
    EXPECT_GE(fixed.pitch, -180.0f);
    EXPECT_LT(fixed.pitch, 180.0f);
  }
  kin_pose bad = pose_of(NAN, 0, 0, 0);
  kin_tip tip;
  kin_fixed_tip_of(&g, &bad, &tip);
  EXPECT_TRUE(isnan(tip.x) && isnan(tip.y) && isnan(tip.z) && isnan(tip.pitch));
}

}  // namespace
