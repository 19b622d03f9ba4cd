// Base angle with atan2 and the yaw offset (paper eq. 20-24 without the arccos sign loss).
#include <gtest/gtest.h>

#include "kin_test_support.h"

namespace {

kin_geometry offset_geometry()
{
  kin_geometry g = default_geometry();
  g.arm_x = -40;
  g.arm_y = 25;
  g.arm_yaw = 30;
  g.base_min = -180;
  g.base_max = 180;
  return g;
}

TEST(KinBase, AllFourQuadrantsWithYawAndArmOffset)
{
  kin_geometry g = offset_geometry();
  const float bases[] = {45, 135, -135, -45, 0, 179, -179};
  for (float base : bases) {
    double heading = (g.arm_yaw + base) * M_PI / 180;
    float x = (float)(g.arm_x + 200 * cos(heading)), y = (float)(g.arm_y + 200 * sin(heading));
    float got, reach;
    ASSERT_EQ(kin_base_angle(&g, x, y, &got, &reach), KIN_OK) << base;
    EXPECT_LT(angle_apart(got, base), 0.01) << base;
    EXPECT_NEAR(reach, 200, 1e-3) << base;
  }
}

TEST(KinBase, BehindTheRangeTheArmLeansBackFromTheOppositeHeading)
{
  kin_geometry g = default_geometry();  // base in [-90, 90], facing +x
  float base, reach;
  ASSERT_EQ(kin_base_angle(&g, -100, -100, &base, &reach), KIN_OK);
  EXPECT_NEAR(base, 45, 0.01);  // faces (+100, +100), the target is behind
  EXPECT_NEAR(reach, -100 * sqrt(2.0), 1e-3);
}

TEST(KinBase, DirectionNeitherFacingNorBehindIsRefused)
{
  kin_geometry g = default_geometry();
  g.base_min = -45;
  g.base_max = 45;
  float base, reach;
  EXPECT_EQ(kin_base_angle(&g, 0, 200, &base, &reach), KIN_BASE_RANGE);
  EXPECT_NEAR(base, 90, 0.01);  // the angle it would have needed
  EXPECT_EQ(kin_base_angle(&g, 10, -200, &base, &reach), KIN_BASE_RANGE);
}

TEST(KinBase, ServoRangeFromZeroTo180)
{
  kin_geometry g = default_geometry();
  g.arm_yaw = -90;  // servo 0 faces world -y, 90 faces +x, 180 faces +y
  g.base_min = 0;
  g.base_max = 180;
  float base, reach;
  ASSERT_EQ(kin_base_angle(&g, 0, 150, &base, &reach), KIN_OK);
  EXPECT_NEAR(base, 180, 0.01);
  EXPECT_NEAR(reach, 150, 1e-3);
  ASSERT_EQ(kin_base_angle(&g, 150, 0, &base, &reach), KIN_OK);
  EXPECT_NEAR(base, 90, 0.01);
}

TEST(KinBase, RangeAcrossTheBackTakesTheHeadingATurnAway)
{
  // A servo range [90, 270]: world headings beyond 180 deg are reached a turn on.
  kin_geometry g = default_geometry();
  g.base_min = 90;
  g.base_max = 270;
  float base, reach;
  ASSERT_EQ(kin_base_angle(&g, -200, 0, &base, &reach), KIN_OK);
  EXPECT_NEAR(base, 180, 0.01);
  ASSERT_EQ(kin_base_angle(&g, -100, -100, &base, &reach), KIN_OK);
  EXPECT_NEAR(base, 225, 0.01);
  EXPECT_NEAR(reach, 100 * sqrt(2.0), 1e-3);
  ASSERT_EQ(kin_base_angle(&g, 100, 100, &base, &reach), KIN_OK);  // ahead: leaning back from 225
  EXPECT_NEAR(base, 225, 0.01);
  EXPECT_NEAR(reach, -100 * sqrt(2.0), 1e-3);
}

TEST(KinBase, OnTheAxisTheBaseDoesNotTurn)
{
  kin_geometry g = offset_geometry();
  float base, reach;
  ASSERT_EQ(kin_base_angle(&g, g.arm_x, g.arm_y, &base, &reach), KIN_OK);
  EXPECT_EQ(base, 0);
  EXPECT_NEAR(reach, 0, 1e-6);
}

TEST(KinBase, NotANumberIsBadInput)
{
  kin_geometry g = default_geometry();
  float base, reach;
  EXPECT_EQ(kin_base_angle(&g, NAN, 0, &base, &reach), KIN_BAD_INPUT);
  EXPECT_EQ(kin_base_angle(&g, 0, INFINITY, &base, &reach), KIN_BAD_INPUT);
}

}  // namespace
