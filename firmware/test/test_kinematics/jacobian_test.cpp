// The Jacobian solvers: the point-to-point iteration, the Cartesian line step, the path check.
// test_kinematics_fixed runs this suite again against the fixed-point build (KIN_FIXED=1).
#include <gtest/gtest.h>

#include "kin_test_support.h"

#ifndef KIN_FIXED
#define KIN_FIXED 0
#endif

namespace {

// The closed form the build links: what kin_solve_with, kin_check_line and the refusals lean on.
kin_status closed_solve(const kin_geometry *g, const kin_target *t, const kin_pose *warm, kin_result *r)
{
  return KIN_FIXED ? kin_solve_fixed(g, t, warm, r) : kin_solve(g, t, warm, r);
}

void expect_within_limits(const kin_geometry &g, const kin_pose &pose)
{
  EXPECT_GE(pose.base, g.base_min);
  EXPECT_LE(pose.base, g.base_max);
  for (int j = 0; j < KIN_JOINTS; ++j) {
    EXPECT_GE(pose.joint[j], g.joint_min[j]) << "joint " << j;
    EXPECT_LE(pose.joint[j], g.joint_max[j]) << "joint " << j;
  }
}

double tip_distance(const kin_tip &a, const kin_tip &b)
{
  return sqrt((a.x - b.x) * (a.x - b.x) + (a.y - b.y) * (a.y - b.y) + (a.z - b.z) * (a.z - b.z));
}

// Distance of `p` from the segment a-b.
double off_line(const kin_tip &a, const kin_tip &b, const kin_tip &p)
{
  const double dx = b.x - a.x, dy = b.y - a.y, dz = b.z - a.z, length2 = dx * dx + dy * dy + dz * dz;
  double t = length2 > 0 ? ((p.x - a.x) * dx + (p.y - a.y) * dy + (p.z - a.z) * dz) / length2 : 0;
  t = t < 0 ? 0 : (t > 1 ? 1 : t);
  const double ex = a.x + t * dx - p.x, ey = a.y + t * dy - p.y, ez = a.z + t * dz - p.z;
  return sqrt(ex * ex + ey * ey + ez * ez);
}

kin_tip tip_at(float x, float y, float z, float pitch)
{
  kin_tip t;
  t.x = x;
  t.y = y;
  t.z = z;
  t.pitch = pitch;
  return t;
}

TEST(KinTip, IsTheWorldForwardKinematicsWithThePitch)
{
  kin_geometry g = default_geometry();
  KinRandom random(31);
  for (int k = 0; k < 200; ++k) {
    kin_pose pose = random_pose(g, random);
    kin_tip tip;
    kin_tip_of(&g, &pose, &tip);
    float x, y, z;
    kin_world_fk(&g, &pose, &x, &y, &z);
    EXPECT_NEAR(tip.x, x, 1e-4);  // the same chain, summed in another order
    EXPECT_NEAR(tip.y, y, 1e-4);
    EXPECT_NEAR(tip.z, z, 1e-4);
    EXPECT_LT(angle_apart(tip.pitch, pose_pitch(pose)), 1e-3);
    EXPECT_GE(tip.pitch, -180.0f);
    EXPECT_LT(tip.pitch, 180.0f);
  }
}

TEST(KinSolveWith, ClosedIsTheBuildsClosedForm)
{
  kin_geometry g = default_geometry();
  for_reachable_targets(g, 32, 300, [&](const kin_pose &, kin_target target) {
    kin_result a, b;
    ASSERT_EQ(kin_solve_with(KIN_SOLVER_CLOSED, &g, &target, nullptr, &a), closed_solve(&g, &target, nullptr, &b));
    EXPECT_EQ(memcmp(&a.pose, &b.pose, sizeof(a.pose)), 0);
  });
}

// Warm: the current pose a few degrees from one that reaches the target, as on a move.
TEST(KinSolveWith, JacobianFromANearbyWarmPoseReachesEveryTarget)
{
  kin_geometry g = default_geometry();
  KinRandom random(33);
  int solved = 0;
  for_reachable_targets(g, 33, 2000, [&](const kin_pose &truth, kin_target target) {
    kin_pose warm = truth;
    for (int j = 0; j < KIN_JOINTS; ++j)
      warm.joint[j] = fmaxf(g.joint_min[j], fminf(g.joint_max[j], truth.joint[j] + (float)random.uniform(-5, 5)));
    kin_result result;
    if (kin_solve_with(KIN_SOLVER_JACOBIAN, &g, &target, &warm, &result) != KIN_OK) {
      EXPECT_EQ(result.status, KIN_NOT_CONVERGED);
      return;
    }
    EXPECT_LE(tip_error(g, target, result.pose), 0.05);
    EXPECT_NEAR(result.residual, tip_error(g, target, result.pose), 1e-3);
    expect_within_limits(g, result.pose);
    ++solved;
  });
  EXPECT_EQ(solved, 2000);
}

// Without a requested pitch the iteration is the paper's, on the position alone: the
// gripper keeps about the pitch it has.
TEST(KinSolveWith, JacobianWithAFreePitchTurnsTheGripperLittle)
{
  kin_geometry g = default_geometry();
  const kin_pose warm = {10, {20, 50, 40}};
  kin_tip from;
  kin_tip_of(&g, &warm, &from);
  kin_target target = target_at(from.x + 10, from.y - 5, from.z + 8);
  kin_result result;
  ASSERT_EQ(kin_solve_with(KIN_SOLVER_JACOBIAN, &g, &target, &warm, &result), KIN_OK);
  EXPECT_LE(tip_error(g, target, result.pose), 0.05);
  EXPECT_LT(angle_apart(result.pitch, from.pitch), 5.0);
  EXPECT_LE(result.iterations, 5);
}

TEST(KinSolveWith, JacobianMeetsARequestedPitch)
{
  kin_geometry g = default_geometry();
  for_reachable_targets(g, 34, 1000, [&](const kin_pose &truth, kin_target target) {
    target.has_pitch = 1;
    target.pitch = (float)pose_pitch(truth);
    kin_pose warm = truth;
    for (int j = 0; j < KIN_JOINTS; ++j)
      warm.joint[j] = fmaxf(g.joint_min[j], fminf(g.joint_max[j], truth.joint[j] + (j == 1 ? 4.0f : -3.0f)));
    kin_result result;
    ASSERT_EQ(kin_solve_with(KIN_SOLVER_JACOBIAN, &g, &target, &warm, &result), KIN_OK);
    EXPECT_LE(tip_error(g, target, result.pose), 0.05);
    EXPECT_LT(angle_apart(result.pitch, target.pitch), 0.05);
    expect_within_limits(g, result.pose);
  });
}

// Cold: no guess at all. Every answer is either a true solution or a refusal the closed
// form agrees is one; most targets are solved.
TEST(KinSolveWith, JacobianColdSolvesMostAndNeverLies)
{
  kin_geometry g = default_geometry();
  int solved = 0, count = 0;
  for_reachable_targets(g, 35, 2000, [&](const kin_pose &, kin_target target) {
    kin_result result;
    const kin_status status = kin_solve_with(KIN_SOLVER_JACOBIAN, &g, &target, nullptr, &result);
    ++count;
    if (status == KIN_OK) {
      ++solved;
      EXPECT_LE(tip_error(g, target, result.pose), 0.05);
      expect_within_limits(g, result.pose);
    } else {
      EXPECT_EQ(status, KIN_NOT_CONVERGED);
    }
  });
  EXPECT_GE(solved, count * 99 / 100);
}

TEST(KinSolveWith, JacobianRefusesAsTheClosedFormDoes)
{
  kin_geometry g = default_geometry();
  kin_target pitched = target_at(150, 0, 60);
  pitched.has_pitch = 1;
  pitched.pitch = 60;
  const kin_target targets[] = {target_at(500, 0, 50), target_at(0, 0, -1), target_at(NAN, 0, 10), pitched};
  for (const kin_target &target : targets) {
    kin_result closed, jacobian;
    const kin_status want = closed_solve(&g, &target, nullptr, &closed);
    ASSERT_NE(want, KIN_OK);
    EXPECT_EQ(kin_solve_with(KIN_SOLVER_JACOBIAN, &g, &target, nullptr, &jacobian), want)
        << kin_status_name(want);
  }
}

// Walks a line to its goal frame by frame; returns the last status.
kin_status walk(const kin_geometry &g, kin_pose &pose, const kin_tip &goal, float max_mm, int *frames,
                double *worst_off_line)
{
  kin_tip start;
  kin_tip_of(&g, &pose, &start);
  *frames = 0;
  *worst_off_line = 0;
  for (int k = 0; k < 1000; ++k) {
    kin_tip before;
    kin_tip_of(&g, &pose, &before);
    // The line's next point, as the controller passes it: the frames cannot add up their
    // misses across the line.
    const double length = tip_distance(start, goal), done = fmin(length, (k + 1) * (double)max_mm);
    kin_tip aim = goal;
    if (length > 0 && done < length) {
      aim.x = (float)(start.x + (goal.x - start.x) * done / length);
      aim.y = (float)(start.y + (goal.y - start.y) * done / length);
      aim.z = (float)(start.z + (goal.z - start.z) * done / length);
    }
    kin_pose next;
    const kin_status status = kin_line_step(&g, &pose, &aim, max_mm + 0.1f, 2.0f, &next);
    if (status != KIN_OK) {
      EXPECT_EQ(memcmp(&next, &pose, sizeof(pose)), 0) << "a failed step moved";
      return status;
    }
    kin_tip after;
    kin_tip_of(&g, &next, &after);
    EXPECT_LE(tip_distance(before, after), max_mm + 0.2);
    *worst_off_line = fmax(*worst_off_line, off_line(start, goal, after));
    expect_within_limits(g, next);
    ++*frames;
    pose = next;
    if (done >= length) break;  // that frame aimed at the goal itself
  }
  return KIN_OK;
}

TEST(KinLineStep, FollowsStraightLinesToTheirGoals)
{
  kin_geometry g = default_geometry();
  KinRandom random(36);
  int lines = 0, followed = 0;
  for (int k = 0; lines < 200 && k < 5000; ++k) {
    kin_pose pose = random_pose(g, random), other = random_pose(g, random);
    kin_tip from, goal;
    kin_tip_of(&g, &pose, &from);
    kin_tip_of(&g, &other, &goal);
    goal.pitch = from.pitch;  // straight lines with the gripper held
    if (from.z < 20 || goal.z < 20) continue;
    if (kin_check_line(&g, &from, &goal, 2.0f) != KIN_OK) continue;
    // Only lines the current elbow side can follow: the closed form, warm, stays on it.
    kin_target target;
    target.x = goal.x, target.y = goal.y, target.z = goal.z, target.pitch = goal.pitch, target.has_pitch = 1;
    kin_result end;
    ASSERT_EQ(kin_solve(&g, &target, &pose, &end), KIN_OK);
    if ((end.pose.joint[1] >= 0) != (pose.joint[1] >= 0) || fabsf(end.pose.base - pose.base) > 90) continue;
    ++lines;
    int frames;
    double worst;
    const kin_status status = walk(g, pose, goal, 3.0f, &frames, &worst);
    if (status != KIN_OK) continue;  // a limit or singularity on the way: refused, not jumped (checked in walk)
    ++followed;
    kin_tip at;
    kin_tip_of(&g, &pose, &at);
    EXPECT_LE(tip_distance(at, goal), 0.005);
    EXPECT_LE(worst, 0.1);
    EXPECT_GE(frames, (int)(tip_distance(from, goal) / 3.0f));
  }
  EXPECT_EQ(lines, 200);
  EXPECT_GE(followed, 180);
}

// The closed form's pose for the tip at (x, y, z) with the gripper at `pitch`.
kin_pose pose_for(const kin_geometry &g, float x, float y, float z, float pitch)
{
  kin_target target = target_at(x, y, z);
  target.has_pitch = 1;
  target.pitch = pitch;
  kin_result solved;
  EXPECT_EQ(kin_solve(&g, &target, nullptr, &solved), KIN_OK) << x << " " << y << " " << z << " " << pitch;
  return solved.pose;
}

TEST(KinLineStep, DescendsAVerticalLineExactly)
{
  kin_geometry g = default_geometry();
  kin_pose pose = pose_for(g, 250, 40, 80, 45);
  const kin_tip goal = tip_at(250, 40, 20, 45);
  int frames;
  double worst;
  ASSERT_EQ(walk(g, pose, goal, 2.0f, &frames, &worst), KIN_OK);
  EXPECT_EQ(frames, 30);
  kin_tip at;
  kin_tip_of(&g, &pose, &at);
  EXPECT_LE(tip_distance(at, goal), 0.005);  // the last frame ends on the goal
  EXPECT_LT(angle_apart(at.pitch, 45), 0.05);
  EXPECT_LE(worst, 0.05);
}

// Given the goal itself every frame, the tip still arrives on it, in as many frames as the
// distance takes.
TEST(KinLineStep, ArrivesOnAGoalPassedEveryFrame)
{
  kin_geometry g = default_geometry();
  kin_pose pose = pose_for(g, 230, -30, 70, 45);
  const kin_tip goal = tip_at(250, 10, 40, 50);
  kin_tip at;
  int frames = 0;
  for (; frames < 100; ++frames) {
    kin_tip_of(&g, &pose, &at);
    if (tip_distance(at, goal) <= 0.002 && angle_apart(at.pitch, goal.pitch) <= 0.05) break;
    kin_pose next;
    ASSERT_EQ(kin_line_step(&g, &pose, &goal, 2.0f, 1.0f, &next), KIN_OK) << "frame " << frames;
    pose = next;
  }
  // 53.9 mm at 2 mm a frame; the pitch turns 5 deg at 1 deg a frame, well within.
  EXPECT_GE(frames, 27);
  EXPECT_LE(frames, 28);
  EXPECT_LE(tip_distance(at, goal), 0.002);
}

TEST(KinLineStep, StopsAtTheEdgeOfTheWorkspaceWithoutAJump)
{
  kin_geometry g = default_geometry();
  kin_pose pose = pose_for(g, 250, 0, 60, 45);
  kin_tip from;
  kin_tip_of(&g, &pose, &from);
  const kin_tip goal = tip_at(600, 0, 100, from.pitch);
  int frames;
  double worst;
  const kin_status status = walk(g, pose, goal, 3.0f, &frames, &worst);
  EXPECT_NE(status, KIN_OK);
  EXPECT_GT(frames, 0);
  EXPECT_LE(worst, 0.1);
}

// From the straight arm (singular: the tip cannot move along the arm) the damped step stays
// bounded: each first frame either keeps to its line and the limits or refuses without
// moving, and a line across the arm is followed.
TEST(KinLineStep, FromTheStraightArmTheDampedStepStaysBounded)
{
  kin_geometry g = default_geometry();
  const kin_pose straight = {0, {0, 0, 0}};
  kin_tip from;
  kin_tip_of(&g, &straight, &from);
  int followed = 0;
  for (const kin_tip &goal : {tip_at(from.x + 20, from.y, from.z - 20, from.pitch),
                              tip_at(from.x, from.y + 15, from.z - 5, from.pitch),
                              tip_at(from.x, from.y, from.z - 10, from.pitch)}) {
    kin_pose pose = straight, next;
    const kin_status status = kin_line_step(&g, &pose, &goal, 2.0f, 2.0f, &next);
    if (status != KIN_OK) {
      EXPECT_EQ(memcmp(&next, &pose, sizeof(pose)), 0);
      continue;
    }
    for (int j = 0; j < KIN_JOINTS; ++j) EXPECT_LE(fabsf(next.joint[j] - pose.joint[j]), 20.0f) << "joint " << j;
    kin_tip at;
    kin_tip_of(&g, &next, &at);
    EXPECT_LE(off_line(from, goal, at), KIN_LINE_TOLERANCE_MM + 1e-3);
    expect_within_limits(g, next);
    ++followed;
  }
  EXPECT_GE(followed, 1);
}

// A frame whose step would take a joint past its limit fails with joint_limits and does not
// move; the same frame the other way along the line is made.
TEST(KinLineStep, AStepPastAJointLimitFailsTheFrame)
{
  const kin_geometry wide = default_geometry();
  const kin_pose start = pose_for(wide, 230, 20, 60, 45);
  kin_tip from;
  kin_tip_of(&wide, &start, &from);
  // The wrist's limit put just past where it is now: one way along a vertical line the
  // wrist turns further, the other way it turns back.
  int refused = 0, made = 0;
  for (const float dz : {-2.0f, 2.0f}) {
    const kin_tip point = tip_at(from.x, from.y, from.z + dz, from.pitch);
    kin_pose unlimited;
    ASSERT_EQ(kin_line_step(&wide, &start, &point, 1e6f, 1e6f, &unlimited), KIN_OK);
    kin_geometry g = wide;
    g.joint_max[2] = start.joint[2] + 0.01f;
    kin_pose next;
    const kin_status status = kin_line_step(&g, &start, &point, 1e6f, 1e6f, &next);
    if (unlimited.joint[2] > g.joint_max[2]) {
      EXPECT_EQ(status, KIN_JOINT_LIMITS);
      EXPECT_EQ(memcmp(&next, &start, sizeof(start)), 0);
      ++refused;
    } else {
      ASSERT_EQ(status, KIN_OK);
      expect_within_limits(g, next);
      ++made;
    }
  }
  EXPECT_EQ(refused, 1);
  EXPECT_EQ(made, 1);
}

// Near the base axis a short step can need a large base turn: past 20 deg in one frame it
// is refused (base_range) rather than swung; a smaller turn is made.
TEST(KinLineStep, ABaseTurnOverTwentyDegreesInAFrameIsRefused)
{
  kin_geometry g = default_geometry();
  // 5 mm from the axis, leaning back: the base at -53 deg.
  const kin_pose start = pose_for(g, -3, 4, 277, -34);
  kin_pose next;
  const kin_tip small_turn = tip_at(-4, 3, 277, -34), large_turn = tip_at(-4.9f, 1, 277, -34);  // 16 and 42 deg
  ASSERT_EQ(kin_line_step(&g, &start, &small_turn, 1e6f, 1e6f, &next), KIN_OK);
  kin_tip at;
  kin_tip_of(&g, &next, &at);
  EXPECT_LE(tip_distance(at, small_turn), 0.005);
  EXPECT_EQ(kin_line_step(&g, &start, &large_turn, 1e6f, 1e6f, &next), KIN_BASE_RANGE);
  EXPECT_EQ(memcmp(&next, &start, sizeof(start)), 0);
}

TEST(KinLineStep, RefusesBadInput)
{
  kin_geometry g = default_geometry();
  kin_pose now = {0, {10, 40, 30}}, next;
  const kin_tip goal = tip_at(200, 0, 50, 60);
  EXPECT_EQ(kin_line_step(&g, &now, &goal, 0.0f, 2.0f, &next), KIN_BAD_INPUT);
  EXPECT_EQ(kin_line_step(&g, &now, &goal, NAN, 2.0f, &next), KIN_BAD_INPUT);
  EXPECT_EQ(kin_line_step(&g, &now, &goal, 2.0f, -1.0f, &next), KIN_BAD_INPUT);
  const kin_tip below = tip_at(200, 0, -5, 60);
  EXPECT_EQ(kin_line_step(&g, &now, &below, 2.0f, 2.0f, &next), KIN_BELOW_TABLE);
  EXPECT_EQ(memcmp(&next, &now, sizeof(now)), 0);
}

// Past the base axis the base would have to swing round: the path check refuses the line,
// and the frames stop at the axis rather than turn the base in one go.
TEST(KinLineStep, AcrossTheBaseAxisTheBaseWouldSwingRound)
{
  kin_geometry g = default_geometry();
  const kin_tip from = tip_at(-3, 4, 277, -34), to = tip_at(25, 25, 273, -34);
  EXPECT_EQ(kin_check_line(&g, &from, &to, 2), KIN_BASE_RANGE);
  kin_pose pose = pose_for(g, from.x, from.y, from.z, from.pitch);
  int frames;
  double worst;
  EXPECT_NE(walk(g, pose, to, 2.0f, &frames, &worst), KIN_OK);
  EXPECT_LE(worst, 0.1);
}

kin_status check_line(const kin_tip &from, const kin_tip &to, float step_mm)
{
  kin_geometry g = default_geometry();
  return kin_check_line(&g, &from, &to, step_mm);
}

TEST(KinCheckLine, AcceptsAReachableSegmentAndNamesTheFirstFailure)
{
  EXPECT_EQ(check_line(tip_at(250, -50, 60, 45), tip_at(250, 50, 60, 45), 5), KIN_OK);
  // Out past the reach on the way.
  EXPECT_EQ(check_line(tip_at(300, 0, 60, 0), tip_at(600, 0, 60, 0), 5), KIN_TOO_FAR);
  // Through the table.
  EXPECT_EQ(check_line(tip_at(250, 50, 10, 45), tip_at(250, 50, -10, 45), 5), KIN_BELOW_TABLE);
  // Both ends reachable, the middle of the way not (the base axis at this pitch and height).
  const kin_tip one_end = tip_at(10, 250, 60, 45), other_end = tip_at(10, -250, 60, 45);
  EXPECT_EQ(check_line(one_end, one_end, 5), KIN_OK);
  EXPECT_EQ(check_line(other_end, other_end, 5), KIN_OK);
  EXPECT_NE(check_line(one_end, other_end, 5), KIN_OK);
  EXPECT_EQ(check_line(tip_at(150, 0, 60, 90), tip_at(150, 1, 60, 90), 0), KIN_BAD_INPUT);
  EXPECT_EQ(check_line(tip_at(150, 0, 60, 90), tip_at(150, 1, NAN, 90), 5), KIN_BAD_INPUT);
}

}  // namespace
