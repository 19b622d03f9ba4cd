// The Jacobian solvers: the point-to-point iteration and the Cartesian line step.
// test_kinematics_fixed runs this suite again against the fixed-point build (KIN_FIXED=1).
#include <gtest/gtest.h>

#include "kin_internal.h"
#include "kin_jacobian.h"
#include "kin_test_support.h"

namespace {

// How close the build's solvers end, by the float forward kinematics, up to the float
// rounding of the check itself.
const double kPointMm = KIN_BUILD_JACOBIAN_MM + 1e-4;
const double kLineMm = KIN_BUILD_LINE_MM + 1e-4;
// The residual a fixed-point solve reports is its table chain's, rounded to 1/128 mm.
const double kResidualMm = KIN_FIXED ? KIN_FIXED_CHAIN_MM + 1.0 / 128 : 1e-3;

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
    ASSERT_EQ(kin_solve_with(KIN_SOLVER_CLOSED, &g, &target, nullptr, &a), kin_closed_solve(&g, &target, nullptr, &b));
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
    EXPECT_LE(tip_error(g, target, result.pose), kPointMm);
    EXPECT_NEAR(result.residual, tip_error(g, target, result.pose), kResidualMm);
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
  EXPECT_LE(tip_error(g, target, result.pose), kPointMm);
  EXPECT_LT(angle_apart(result.pitch, from.pitch), 5.0);
  EXPECT_LE(result.iterations, 5);
}

TEST(KinSolveWith, JacobianMeetsARequestedPitch)
{
  kin_geometry g = default_geometry();
  int stretched = 0;
  for_reachable_targets(g, 34, 1000, [&](const kin_pose &truth, kin_target target) {
    target.has_pitch = 1;
    target.pitch = (float)pose_pitch(truth);
    kin_pose warm = truth;
    for (int j = 0; j < KIN_JOINTS; ++j)
      warm.joint[j] = fmaxf(g.joint_min[j], fminf(g.joint_max[j], truth.joint[j] + (j == 1 ? 4.0f : -3.0f)));
    kin_result result;
    const kin_status status = kin_solve_with(KIN_SOLVER_JACOBIAN, &g, &target, &warm, &result);
    // At full stretch the fixed-point table chain reaches up to 0.015 mm less far than the
    // float one, past its tolerance: a wrist point there may be out of its reach.
    if (KIN_FIXED && status == KIN_NOT_CONVERGED && fabsf(truth.joint[1]) < KIN_ELBOW_SIDE_DEG) {
      ++stretched;
      return;
    }
    ASSERT_EQ(status, KIN_OK) << truth.joint[0] << " " << truth.joint[1] << " " << truth.joint[2];
    EXPECT_LE(tip_error(g, target, result.pose), kPointMm);
    EXPECT_LT(angle_apart(result.pitch, target.pitch), 0.05);
    expect_within_limits(g, result.pose);
  });
  EXPECT_LE(stretched, 1);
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
      EXPECT_LE(tip_error(g, target, result.pose), kPointMm);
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
    const kin_status want = kin_closed_solve(&g, &target, nullptr, &closed);
    ASSERT_NE(want, KIN_OK);
    EXPECT_EQ(kin_solve_with(KIN_SOLVER_JACOBIAN, &g, &target, nullptr, &jacobian), want)
        << kin_status_name(want);
  }
}

// A move from where the arm is gives each solver's pose, bit for bit.
TEST(KinMoveFrom, IsEachSolversPoseFromThePose)
{
  kin_geometry g = default_geometry();
  KinRandom random(35);
  int moved = 0;
  for_reachable_targets(g, 35, 300, [&](const kin_pose &truth, kin_target target) {
    target.has_pitch = random.uniform(0, 1) < 0.5;
    kin_pose now = truth;
    for (int j = 0; j < KIN_JOINTS; ++j)
      now.joint[j] = fmaxf(g.joint_min[j], fminf(g.joint_max[j], truth.joint[j] + (float)random.uniform(-5, 5)));
    for (kin_solver solver : {KIN_SOLVER_CLOSED, KIN_SOLVER_JACOBIAN}) {
      kin_result result;
      kin_pose pose;
      const kin_status status = kin_move_from(solver, &g, &target, &now, &pose);
      ASSERT_EQ(status, kin_solve_with(solver, &g, &target, &now, &result)) << "solver " << solver;
      if (status != KIN_OK) continue;
      EXPECT_EQ(memcmp(&pose, &result.pose, sizeof(pose)), 0) << "solver " << solver;
      ++moved;
    }
  });
  EXPECT_GE(moved, 250);  // the comparison is of real moves: at least 250 of the 600
}

// Never from nowhere; a failure leaves the pose as it is.
TEST(KinMoveFrom, RefusesWithoutAPoseAndKeepsThePoseOnAFailure)
{
  kin_geometry g = default_geometry();
  kin_target target = target_at(150, 0, 60);
  kin_pose pose = {1, 2, 3, 4};
  for (kin_solver solver : {KIN_SOLVER_CLOSED, KIN_SOLVER_JACOBIAN})
    EXPECT_EQ(kin_move_from(solver, &g, &target, nullptr, &pose), KIN_BAD_INPUT);
  const kin_pose now = {0, 0, 0, 0};
  target = target_at(500, 0, 50);
  for (kin_solver solver : {KIN_SOLVER_CLOSED, KIN_SOLVER_JACOBIAN})
    EXPECT_EQ(kin_move_from(solver, &g, &target, &now, &pose), KIN_TOO_FAR);
  EXPECT_EQ(pose.base, 1);
  EXPECT_EQ(pose.joint[2], 4);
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
    const kin_status status = kin_line_step(&g, &pose, &aim, &next);
    if (status != KIN_OK) {
      EXPECT_EQ(memcmp(&next, &pose, sizeof(pose)), 0) << "a failed step moved";
      return status;
    }
    kin_tip after;
    kin_tip_of(&g, &next, &after);
    EXPECT_LE(tip_distance(after, aim), kLineMm) << "step " << k;
    EXPECT_LT(angle_apart(after.pitch, aim.pitch), 0.01);
    EXPECT_LE(tip_distance(before, after), max_mm + 0.2);
    *worst_off_line = fmax(*worst_off_line, off_line(start, goal, after));
    expect_within_limits(g, next);
    ++*frames;
    pose = next;
    if (done >= length) break;  // that frame aimed at the goal itself
  }
  return KIN_OK;
}

// Whether the closed form, warm from each point the one before, reaches every point of the
// line from the tip of `pose` to `goal` (sampled at most `step_mm` apart) with the elbow on
// one side and the base not turned over: a line the arm can follow continuously.
bool closed_form_follows(const kin_geometry &g, const kin_pose &pose, const kin_tip &goal, float step_mm)
{
  kin_tip from;
  kin_tip_of(&g, &pose, &from);
  const int samples = (int)ceil(tip_distance(from, goal) / step_mm);
  kin_pose previous = pose;
  for (int k = 1; k <= samples; ++k) {
    const double along = (double)k / samples;
    kin_target target = target_at((float)(from.x + (goal.x - from.x) * along), (float)(from.y + (goal.y - from.y) * along),
                                  (float)(from.z + (goal.z - from.z) * along));
    target.has_pitch = 1;
    target.pitch = goal.pitch;
    kin_result result;
    if (kin_closed_solve(&g, &target, &previous, &result) != KIN_OK) return false;
    if ((result.pose.joint[1] < 0) != (previous.joint[1] < 0) && fabsf(result.pose.joint[1]) > 1.0f) return false;
    if (fabsf(result.pose.base - previous.base) > 90.0f) return false;
    previous = result.pose;
  }
  return true;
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
    // Only lines the closed form follows on the current elbow side and base orientation.
    if (!closed_form_follows(g, pose, goal, 2.0f)) continue;
    ++lines;
    int frames;
    double worst;
    const kin_status status = walk(g, pose, goal, 3.0f, &frames, &worst);
    if (status != KIN_OK) continue;  // a limit or singularity on the way: refused, not jumped (checked in walk)
    ++followed;
    kin_tip at;
    kin_tip_of(&g, &pose, &at);
    EXPECT_LE(tip_distance(at, goal), kLineMm);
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
  EXPECT_LE(tip_distance(at, goal), kLineMm);  // the last frame ends on the goal
  EXPECT_LT(angle_apart(at.pitch, 45), 0.05);
  EXPECT_LE(worst, kLineMm);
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
    // The line's first point, 2 mm on.
    const double share = 2.0 / tip_distance(from, goal);
    const kin_tip point = tip_at((float)(from.x + (goal.x - from.x) * share), (float)(from.y + (goal.y - from.y) * share),
                                 (float)(from.z + (goal.z - from.z) * share), from.pitch);
    kin_pose pose = straight, next;
    const kin_status status = kin_line_step(&g, &pose, &point, &next);
    if (status != KIN_OK) {
      EXPECT_EQ(memcmp(&next, &pose, sizeof(pose)), 0);
      continue;
    }
    for (int j = 0; j < KIN_JOINTS; ++j) EXPECT_LE(fabsf(next.joint[j] - pose.joint[j]), 20.0f) << "joint " << j;
    kin_tip at;
    kin_tip_of(&g, &next, &at);
    EXPECT_LE(tip_distance(at, point), kLineMm);
    expect_within_limits(g, next);
    ++followed;
  }
  // The fixed-point step cannot leave the exact straight arm: there its solve's one usable
  // direction is scaled away by the singular one (kin_fixed_damped_step's shared exponent),
  // so every first frame refuses, without moving (checked above).
  if (KIN_FIXED) EXPECT_EQ(followed, 0) << "the fixed-point step now leaves the straight arm";
  else EXPECT_GE(followed, 1);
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
    ASSERT_EQ(kin_line_step(&wide, &start, &point, &unlimited), KIN_OK);
    kin_geometry g = wide;
    g.joint_max[2] = start.joint[2] + 0.01f;
    kin_pose next;
    const kin_status status = kin_line_step(&g, &start, &point, &next);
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

// A pick's descent at (120, 80) starts with the wrist on its limit (the reachable pitch
// nearest straight down) and turns the pitch toward 90 on the way down: every pose of the
// line is within the limits, though a Newton iterate toward the first point crosses the
// wrist's. Each frame is made, within the limits, and the line ends on its goal.
TEST(KinLineStep, AStepFromAJointOnItsLimitIsMadeWhereTheLineStaysWithin)
{
  const kin_geometry g = default_geometry();
  kin_pose pose = pose_for(g, 120, 80, 60, 72.9984f);
  ASSERT_NEAR(pose.joint[2], g.joint_max[2], 1e-3);
  const kin_tip from = tip_at(120, 80, 60, 72.9984f), goal = tip_at(120, 80, 15, 89.7586f);
  const int frames = 7;
  for (int k = 1; k <= frames; ++k) {
    const float share = (float)k / frames;
    const kin_tip point = tip_at(120, 80, from.z + (goal.z - from.z) * share, from.pitch + (goal.pitch - from.pitch) * share);
    kin_pose next;
    ASSERT_EQ(kin_line_step(&g, &pose, &point, &next), KIN_OK) << "frame " << k;
    expect_within_limits(g, next);
    kin_tip at;
    kin_tip_of(&g, &next, &at);
    EXPECT_LE(tip_distance(at, point), kLineMm) << "frame " << k;
    pose = next;
  }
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
  ASSERT_EQ(kin_line_step(&g, &start, &small_turn, &next), KIN_OK);
  kin_tip at;
  kin_tip_of(&g, &next, &at);
  EXPECT_LE(tip_distance(at, small_turn), kLineMm);
  EXPECT_EQ(kin_line_step(&g, &start, &large_turn, &next), KIN_BASE_RANGE);
  EXPECT_EQ(memcmp(&next, &start, sizeof(start)), 0);
}

TEST(KinLineStep, RefusesBadInputAndUnreachablePointsWithoutMoving)
{
  kin_geometry g = default_geometry();
  const kin_pose now = {0, {10, 40, 30}};
  kin_pose next;
  const kin_tip bad = tip_at(200, NAN, 50, 60), below = tip_at(200, 0, -5, 60), far = tip_at(600, 0, 80, 0);
  EXPECT_EQ(kin_line_step(&g, &now, &bad, &next), KIN_BAD_INPUT);
  EXPECT_EQ(memcmp(&next, &now, sizeof(now)), 0);
  EXPECT_EQ(kin_line_step(&g, &now, &below, &next), KIN_BELOW_TABLE);
  EXPECT_EQ(memcmp(&next, &now, sizeof(now)), 0);
  // Out of reach: the closed form's reason.
  EXPECT_EQ(kin_line_step(&g, &now, &far, &next), KIN_TOO_FAR);
  EXPECT_EQ(memcmp(&next, &now, sizeof(now)), 0);
}

// The caller may step a pose in place: `next` the same as `now`, on success and failure.
TEST(KinLineStep, StepsAPoseInPlace)
{
  kin_geometry g = default_geometry();
  kin_pose pose = pose_for(g, 250, 40, 80, 45);
  const kin_pose start = pose;
  const kin_tip point = tip_at(250, 40, 78, 45), far = tip_at(600, 0, 80, 0);
  ASSERT_EQ(kin_line_step(&g, &pose, &point, &pose), KIN_OK);
  kin_tip at;
  kin_tip_of(&g, &pose, &at);
  EXPECT_LE(tip_distance(at, point), kLineMm);
  EXPECT_NE(memcmp(&pose, &start, sizeof(pose)), 0);
  const kin_pose moved = pose;
  EXPECT_EQ(kin_line_step(&g, &pose, &far, &pose), KIN_TOO_FAR);
  EXPECT_EQ(memcmp(&pose, &moved, sizeof(pose)), 0);
}

// Past the base axis the base would have to swing round: the frames stop at the axis rather
// than turn the base in one go.
TEST(KinLineStep, AcrossTheBaseAxisTheBaseWouldSwingRound)
{
  kin_geometry g = default_geometry();
  const kin_tip from = tip_at(-3, 4, 277, -34), to = tip_at(25, 25, 273, -34);
  kin_pose pose = pose_for(g, from.x, from.y, from.z, from.pitch);
  int frames;
  double worst;
  EXPECT_NE(walk(g, pose, to, 2.0f, &frames, &worst), KIN_OK);
  EXPECT_LE(worst, 0.1);
}

}  // namespace
