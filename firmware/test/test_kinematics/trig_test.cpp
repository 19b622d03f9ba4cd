// The integer kernels the fixed-point solver is built on, against double arithmetic.
#include <gtest/gtest.h>
#include <math.h>

#include "kin_test_support.h"
#include "kin_trig.h"

namespace {

TEST(KinTrig, IsqrtIsTheFloorOfTheRootForEverySixteenBitValue)
{
  for (uint32_t value = 0; value < 0x10000UL; ++value) {
    const uint32_t root = kin_trig_isqrt(value);
    ASSERT_LE(root * root, value) << value;
    ASSERT_GT((root + 1) * (root + 1), value) << value;
  }
}

TEST(KinTrig, IsqrtIsTheFloorOfTheRootAcrossThirtyTwoBits)
{
  KinRandom random(5);
  for (int n = 0; n < 200000; ++n) {
    const uint32_t value = n < 64 ? (n < 32 ? 1UL << (n % 32) : 0xFFFFFFFFUL >> (n % 32))
                                  : (uint32_t)random.uniform(0, 4294967295.0);
    const uint64_t root = kin_trig_isqrt(value);
    ASSERT_LE(root * root, value) << value;
    ASSERT_GT((root + 1) * (root + 1), (uint64_t)value) << value;
  }
}

TEST(KinTrig, FractionIsTheRoundedQuotient)
{
  KinRandom random(6);
  for (int n = 0; n < 200000; ++n) {
    const int32_t whole = 1 + (int32_t)random.uniform(0, 65534);
    const int32_t part = (int32_t)lround(random.uniform(-whole, whole));
    const double exact = part * 32768.0 / whole;
    ASSERT_LE(fabs(kin_trig_fraction_q15(part, whole) - exact), 0.5 + 1e-9) << part << " / " << whole;
  }
  EXPECT_EQ(kin_trig_fraction_q15(700, 700), 32768);
  EXPECT_EQ(kin_trig_fraction_q15(-700, 700), -32768);
  EXPECT_EQ(kin_trig_fraction_q15(0, 1), 0);
}

TEST(KinTrig, Atan2AndSincosAgreeWithLibmAtEveryScale)
{
  KinRandom random(7);
  const double units_per_radian = KIN_TRIG_TURN / (2 * M_PI);
  for (int n = 0; n < 100000; ++n) {
    const double scale = pow(2.0, random.uniform(0, 29));
    const int32_t y = (int32_t)(random.uniform(-1, 1) * scale), x = (int32_t)(random.uniform(-1, 1) * scale);
    if (x == 0 && y == 0) continue;
    const double angle = atan2((double)y, (double)x) * units_per_radian;
    // The table's 2e-5 rad, and up to 2^-14 rad more where both inputs lose their low bits
    // to the shift below 2^16.
    const double allowed = (2e-5 + 1.0 / 16384) * units_per_radian;
    ASSERT_LE(fabs(remainder(kin_trig_atan2(y, x) - angle, (double)KIN_TRIG_TURN)), allowed) << y << " " << x;
    int32_t sine, cosine;
    const int32_t turn_angle = (int32_t)random.uniform(-3.0 * KIN_TRIG_TURN, 3.0 * KIN_TRIG_TURN);
    kin_trig_sincos_q15(turn_angle, &sine, &cosine);
    ASSERT_NEAR(sine, 32768 * sin(turn_angle / units_per_radian), 3.0) << turn_angle;
    ASSERT_NEAR(cosine, 32768 * cos(turn_angle / units_per_radian), 3.0) << turn_angle;
    ASSERT_EQ(kin_trig_sin_q15(turn_angle), sine);
    ASSERT_EQ(kin_trig_cos_q15(turn_angle), cosine);
  }
}

TEST(KinTrig, FixedResultPositionIsTheForwardKinematicsOfItsPose)
{
  kin_geometry g = default_geometry();
  g.arm_x = 12.5f;
  g.arm_y = -40.0f;
  g.arm_yaw = 30.0f;
  g.base_min = -170.0f;
  g.base_max = 170.0f;
  for_reachable_targets(g, 9, 2000, [&](const kin_pose &, const kin_target &target) {
    kin_result result;
    ASSERT_EQ(kin_solve_fixed(&g, &target, nullptr, &result), KIN_OK);
    float x, y, z;
    kin_world_fk(&g, &result.pose, &x, &y, &z);
    const double apart = sqrt((x - result.x) * (x - result.x) + (y - result.y) * (y - result.y) +
                              (z - result.z) * (z - result.z));
    EXPECT_LT(apart, 0.1) << target.x << " " << target.y << " " << target.z;
  });
}

}  // namespace
