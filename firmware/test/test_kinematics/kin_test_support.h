// Helpers shared by the kinematics suites: seeded sampling of poses within limits.
#ifndef HUEPICK_KIN_TEST_SUPPORT_H
#define HUEPICK_KIN_TEST_SUPPORT_H

#include <gtest/gtest.h>
#include <math.h>
#include <stdint.h>

#include "kinematics.h"

struct KinRandom {
  uint64_t state;
  explicit KinRandom(uint64_t seed) : state(seed ? seed : 1) {}
  double uniform(double low, double high)
  {
    state ^= state << 13;
    state ^= state >> 7;
    state ^= state << 17;
    return low + (high - low) * ((state >> 11) * (1.0 / 9007199254740992.0));
  }
};

inline kin_geometry default_geometry()
{
  kin_geometry g;
  kin_default_geometry(&g);
  return g;
}

// Limits that exclude the straight elbow and the straight wrist and keep the shoulder
// forward: the free pitch's answers lie on edges of every joint.
inline kin_geometry narrow_limits_geometry()
{
  kin_geometry g = default_geometry();
  g.joint_min[0] = 10;
  g.joint_max[0] = 80;
  g.joint_min[1] = 20;
  g.joint_max[1] = 120;
  g.joint_min[2] = -60;
  g.joint_max[2] = -10;
  return g;
}

inline kin_pose random_pose(const kin_geometry &g, KinRandom &random)
{
  kin_pose pose;
  pose.base = (float)random.uniform(g.base_min, g.base_max);
  for (int j = 0; j < KIN_JOINTS; ++j) pose.joint[j] = (float)random.uniform(g.joint_min[j], g.joint_max[j]);
  return pose;
}

inline kin_target target_at(float x, float y, float z)
{
  kin_target t;
  t.x = x;
  t.y = y;
  t.z = z;
  t.pitch = 0;
  t.has_pitch = 0;
  return t;
}

inline kin_target target_of(const kin_geometry &g, const kin_pose &pose)
{
  kin_target t = target_at(0, 0, 0);
  kin_world_fk(&g, &pose, &t.x, &t.y, &t.z);
  return t;
}

// Visits `count` random poses within the limits whose tip is on or above the table, with
// the target each reaches; stops early once the test has a fatal failure.
template <typename Visit>
void for_reachable_targets(const kin_geometry &g, uint64_t seed, int count, Visit visit)
{
  KinRandom random(seed);
  for (int tried = 0; tried < count && !::testing::Test::HasFatalFailure();) {
    kin_pose truth = random_pose(g, random);
    kin_target target = target_of(g, truth);
    if (target.z < 0) continue;
    ++tried;
    visit(truth, target);
  }
}

inline double tip_error(const kin_geometry &g, const kin_target &t, const kin_pose &pose)
{
  float x, y, z;
  kin_world_fk(&g, &pose, &x, &y, &z);
  return sqrt((x - t.x) * (x - t.x) + (y - t.y) * (y - t.y) + (z - t.z) * (z - t.z));
}

inline double pose_pitch(const kin_pose &pose) { return pose.joint[0] + pose.joint[1] + pose.joint[2] - 90.0; }

// Difference of two angles in degrees, folded into [0, 180].
inline double angle_apart(double a, double b) { return fabs(remainder(a - b, 360.0)); }

#endif
