// Forward kinematics and Jacobian (paper eq. 26-27, 41-46) against hand-computed poses.
#include <gtest/gtest.h>

#include "kin_test_support.h"

namespace {

void expect_planar(const kin_geometry &g, float j1, float j2, float j3, double reach, double height)
{
  const float joint[KIN_JOINTS] = {j1, j2, j3};
  float r, h;
  kin_planar_fk(&g, joint, &r, &h);
  EXPECT_NEAR(r, reach, 1e-3) << j1 << " " << j2 << " " << j3;
  EXPECT_NEAR(h, height, 1e-3) << j1 << " " << j2 << " " << j3;
}

TEST(KinForward, HandComputedPlanarPoses)
{
  kin_geometry g = default_geometry();
  expect_planar(g, 0, 0, 0, 0, 353);            // straight up
  expect_planar(g, 90, 0, 0, 353, 0);           // straight forward at shoulder height
  expect_planar(g, -90, 0, 0, -353, 0);         // leaning back
  expect_planar(g, 0, 90, 90, 98, 105 - 150);   // L1 up, L2 forward, L3 down
  expect_planar(g, 30, 60, 0, 105 * 0.5 + 98 + 150, 105 * sqrt(3.0) / 2);
  expect_planar(g, 0, 90, 0, 248, 105);
}

TEST(KinForward, WorldPoseAddsBaseYawAndArmPosition)
{
  kin_geometry g = default_geometry();
  g.arm_x = 10;
  g.arm_y = 20;
  g.arm_yaw = 30;
  kin_pose pose = {60, {90, 0, 0}};  // heading 90 deg in the world, arm horizontal
  float x, y, z;
  kin_world_fk(&g, &pose, &x, &y, &z);
  EXPECT_NEAR(x, 10, 1e-3);
  EXPECT_NEAR(y, 20 + 353, 1e-3);
  EXPECT_NEAR(z, 70, 1e-3);
}

TEST(KinForward, JacobianMatchesCentralDifferences)
{
  kin_geometry g = default_geometry();
  KinRandom random(7);
  const double step_deg = 0.05;
  const double step_rad = step_deg * M_PI / 180;
  for (int n = 0; n < 500; ++n) {
    kin_pose pose = random_pose(g, random);
    float jacobian[2][KIN_JOINTS];
    kin_planar_jacobian(&g, pose.joint, jacobian);
    for (int j = 0; j < KIN_JOINTS; ++j) {
      float plus[KIN_JOINTS], minus[KIN_JOINTS];
      for (int k = 0; k < KIN_JOINTS; ++k) plus[k] = minus[k] = pose.joint[k];
      plus[j] += (float)step_deg;
      minus[j] -= (float)step_deg;
      float r_plus, h_plus, r_minus, h_minus;
      kin_planar_fk(&g, plus, &r_plus, &h_plus);
      kin_planar_fk(&g, minus, &r_minus, &h_minus);
      EXPECT_NEAR(jacobian[0][j], (r_plus - r_minus) / (2 * step_rad), 0.5) << "joint " << j;
      EXPECT_NEAR(jacobian[1][j], (h_plus - h_minus) / (2 * step_rad), 0.5) << "joint " << j;
    }
  }
}

TEST(KinForward, JacobianOfTheStraightArmHasNoHeightRow)
{
  // The singular pose of the paper: J J^T is rank one, the plain pseudo-inverse fails.
  kin_geometry g = default_geometry();
  const float straight[KIN_JOINTS] = {0, 0, 0};
  float jacobian[2][KIN_JOINTS];
  kin_planar_jacobian(&g, straight, jacobian);
  EXPECT_NEAR(jacobian[0][0], 353, 1e-3);
  EXPECT_NEAR(jacobian[0][1], 248, 1e-3);
  EXPECT_NEAR(jacobian[0][2], 150, 1e-3);
  for (int j = 0; j < KIN_JOINTS; ++j) EXPECT_NEAR(jacobian[1][j], 0, 1e-3);
}

TEST(KinStatus, NamesAreTheWireWords)
{
  EXPECT_STREQ(kin_status_name(KIN_OK), "ok");
  EXPECT_STREQ(kin_status_name(KIN_TOO_FAR), "too_far");
  EXPECT_STREQ(kin_status_name(KIN_TOO_CLOSE), "too_close");
  EXPECT_STREQ(kin_status_name(KIN_BELOW_TABLE), "below_table");
  EXPECT_STREQ(kin_status_name(KIN_BASE_RANGE), "base_range");
  EXPECT_STREQ(kin_status_name(KIN_JOINT_LIMITS), "joint_limits");
  EXPECT_STREQ(kin_status_name(KIN_NOT_CONVERGED), "not_converged");
  EXPECT_STREQ(kin_status_name(KIN_BAD_INPUT), "bad_input");
}

}  // namespace
