// Without a requested pitch the closed forms take the reachable pitch nearest default_pitch:
// proved against a brute-force scan of requested pitches on grids of targets, workspace
// edges and narrow limits included.
#include <gtest/gtest.h>

#include <vector>

#include "kin_test_support.h"

namespace {

typedef kin_status (*Solver)(const kin_geometry *, const kin_target *, const kin_pose *, kin_result *);

const double kScanStepDeg = 0.05;

// The reachable pitch nearest the default one by a scan of requested pitches outward from
// it, both ways, kScanStepDeg apart; how far from the default it is (deg), or -1 if none.
double scanned_offset(const kin_geometry &g, kin_target target)
{
  target.has_pitch = 1;
  kin_result result;
  for (int k = 0; k * kScanStepDeg <= 180.0; ++k)
    for (int side = -1; side <= 1; side += 2) {
      target.pitch = (float)(g.default_pitch + side * k * kScanStepDeg);
      if (kin_solve(&g, &target, nullptr, &result) == KIN_OK) return k * kScanStepDeg;
    }
  return -1;
}

struct FreePitchCase {
  const char *name;
  Solver solve;
  double pitch_deg;  // how far the free pitch may lie from the float scan's
  double error_mm;
};

class KinFreePitch : public ::testing::TestWithParam<FreePitchCase> {};

// Solves each target with the pitch free and compares with the scan; `reachable` counts
// the targets the scan found a pitch for.
void expect_nearest_pitches(const FreePitchCase &c, const kin_geometry &g, const std::vector<kin_target> &targets,
                            int *reachable)
{
  *reachable = 0;
  for (const kin_target &target : targets) {
    SCOPED_TRACE(::testing::Message() << "target " << target.x << " " << target.y << " " << target.z);
    const double scanned = scanned_offset(g, target);
    kin_result result;
    const kin_status status = c.solve(&g, &target, nullptr, &result);
    if (scanned < 0) {
      // No scanned pitch reaches it: a solution may only be a window narrower than a scan
      // step, and then a real one.
      if (status == KIN_OK) {
        EXPECT_LE(tip_error(g, target, result.pose), c.error_mm);
      }
      continue;
    }
    ++*reachable;
    ASSERT_EQ(status, KIN_OK) << "the scan reaches it " << scanned << " deg from the default pitch";
    EXPECT_LE(tip_error(g, target, result.pose), c.error_mm);
    for (int j = 0; j < KIN_JOINTS; ++j) {
      EXPECT_GE(result.pose.joint[j], g.joint_min[j] - 1e-3) << "joint " << j;
      EXPECT_LE(result.pose.joint[j], g.joint_max[j] + 1e-3) << "joint " << j;
    }
    const double offset = angle_apart(result.pitch, g.default_pitch);
    // Never farther than the scan's; nearer only within a step (the scan's resolution).
    EXPECT_LE(offset, scanned + c.pitch_deg);
    EXPECT_GE(offset, scanned - kScanStepDeg - c.pitch_deg);
  }
}

// Targets in the arm's plane and off it, on a grid over the whole workspace and beyond.
std::vector<kin_target> grid_targets()
{
  std::vector<kin_target> targets;
  for (float x = -380; x <= 380; x += 38)
    for (float z = 0; z <= 440; z += 40) targets.push_back(target_at(x, x > 0 ? 0.4f * x : 25.0f, z));
  return targets;
}

// Targets a hair inside and outside the farthest and nearest reach from the shoulder axis.
std::vector<kin_target> edge_targets(const kin_geometry &g)
{
  std::vector<kin_target> targets;
  const float farthest = g.L1 + g.L2 + g.L3;
  for (float radius : {farthest - 0.5f, farthest - 0.05f, farthest + 0.05f, 60.0f, 48.0f, 30.0f})
    for (int k = 0; k < 12; ++k) {
      const float angle = (float)(k * 15.0 * M_PI / 180.0);
      const float z = g.base_h + radius * cosf(angle);
      if (z >= 0) targets.push_back(target_at(radius * sinf(angle), 0, z));
    }
  return targets;
}

TEST_P(KinFreePitch, GridMatchesTheScan)
{
  kin_geometry g = default_geometry();
  int reachable;
  expect_nearest_pitches(GetParam(), g, grid_targets(), &reachable);
  EXPECT_GT(reachable, 100);
}

TEST_P(KinFreePitch, WorkspaceEdgesMatchTheScan)
{
  kin_geometry g = default_geometry();
  int reachable;
  expect_nearest_pitches(GetParam(), g, edge_targets(g), &reachable);
  EXPECT_GT(reachable, 12);
}

TEST_P(KinFreePitch, NarrowLimitsMatchTheScan)
{
  kin_geometry g = narrow_limits_geometry();
  std::vector<kin_target> targets;
  for_reachable_targets(g, 31, 150, [&](const kin_pose &, kin_target target) { targets.push_back(target); });
  int reachable;
  expect_nearest_pitches(GetParam(), g, targets, &reachable);
  EXPECT_EQ(reachable, 150);
}

TEST_P(KinFreePitch, AnotherDefaultPitchAndAFoldingElbowMatchTheScan)
{
  kin_geometry g = default_geometry();
  g.default_pitch = 20;
  g.joint_min[1] = -180;
  g.joint_max[1] = 180;
  g.joint_max[2] = 135;
  std::vector<kin_target> targets = grid_targets();
  for (const kin_target &t : edge_targets(g)) targets.push_back(t);
  int reachable;
  expect_nearest_pitches(GetParam(), g, targets, &reachable);
  EXPECT_GT(reachable, 100);
}

INSTANTIATE_TEST_SUITE_P(Formats, KinFreePitch,
                         ::testing::Values(FreePitchCase{"float", kin_solve, 0.05, 0.1},
                                           FreePitchCase{"fixed", kin_solve_fixed, 0.25, 0.5}),
                         [](const ::testing::TestParamInfo<FreePitchCase> &info) {
                           return std::string(info.param.name);
                         });

}  // namespace
