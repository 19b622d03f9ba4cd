#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <random>
#include <vector>

#include "motion.h"

namespace {
typedef std::vector<float> pose;

pose position() {
  pose p(MOTION_AXES);
  motion_position(p.data());
  return p;
}

pose velocity() {
  pose v(MOTION_AXES);
  motion_velocity(v.data());
  return v;
}

pose make(float a, float b, float c, float d, float e, float f) { return pose{a, b, c, d, e, f}; }

// Frame-by-frame positions, the first being the pose before the first tick.
struct recorder {
  std::vector<pose> frames;
  int arrivals = 0;
  int arrival_frame = -1;
  void start() { frames.assign(1, position()); }
  void tick() {
    if (motion_tick()) {
      arrivals++;
      arrival_frame = (int)frames.size();
    }
    frames.push_back(position());
  }
  void run(int count) {
    for (int i = 0; i < count; i++) tick();
  }
  float frame_velocity(size_t k, int axis) const {  // over the step ending at frame k
    return (frames[k][axis] - frames[k - 1][axis]) / MOTION_FRAME_S;
  }
  float peak_speed(int axis) const {
    float peak = 0;
    for (size_t k = 1; k < frames.size(); k++) peak = std::max(peak, std::fabs(frame_velocity(k, axis)));
    return peak;
  }
  float peak_accel(int axis) const {
    float peak = 0;
    for (size_t k = 2; k < frames.size(); k++) {
      peak = std::max(peak, std::fabs(frame_velocity(k, axis) - frame_velocity(k - 1, axis)) / MOTION_FRAME_S);
    }
    return peak;
  }
};

const float kSpeed = 90.0f, kAccel = 180.0f;
}  // namespace

TEST(Motion, AllAxesArriveTogetherOnTheSameCurve) {
  pose start = make(0, 10, 20, 30, 0, 0);
  pose goal = make(60, -20, 25, 30, 10, 60);
  motion_init(start.data());
  motion_move_to(goal.data(), kSpeed, kAccel);
  EXPECT_TRUE(motion_busy());
  recorder r;
  r.start();
  r.run(400);
  ASSERT_EQ(r.arrivals, 1);
  ASSERT_FALSE(motion_busy());
  for (size_t k = 0; k < r.frames.size(); k++) {
    // Every moving axis has covered the same fraction of its distance at every frame.
    float progress = (r.frames[k][0] - start[0]) / (goal[0] - start[0]);
    for (int axis = 1; axis < MOTION_AXES; axis++) {
      if (goal[axis] == start[axis]) {
        EXPECT_FLOAT_EQ(r.frames[k][axis], start[axis]);
      } else {
        EXPECT_NEAR((r.frames[k][axis] - start[axis]) / (goal[axis] - start[axis]), progress, 1e-4);
      }
    }
  }
  for (int axis = 0; axis < MOTION_AXES; axis++) EXPECT_FLOAT_EQ(r.frames.back()[axis], goal[axis]);
}

TEST(Motion, SpeedAndAccelerationStayWithinTheLimitsAndTheMoveIsNotSlow) {
  struct {
    float distance, speed, accel;
  } cases[] = {{90, 90, 180}, {5, 90, 180}, {170, 30, 1000}, {40, 360, 100}, {0.5f, 10, 10}};
  for (const auto &c : cases) {
    pose start(MOTION_AXES, 0.0f), goal(MOTION_AXES, 0.0f);
    goal[1] = c.distance;
    goal[2] = -c.distance / 2;
    motion_init(start.data());
    motion_move_to(goal.data(), c.speed, c.accel);
    recorder r;
    r.start();
    r.run(5000);
    ASSERT_EQ(r.arrivals, 1);
    EXPECT_LE(r.peak_speed(1), c.speed * 1.001f) << c.distance;
    EXPECT_LE(r.peak_accel(1), c.accel * 1.02f) << c.distance;
    // Minimum-jerk timing: no slower than 1.25x the tighter of the two rest-to-rest bounds.
    float bound = std::max(1.875f * c.distance / c.speed, std::sqrt(5.7735f * c.distance / c.accel));
    EXPECT_LE(motion_duration(), 1.25f * bound + MOTION_FRAME_S) << c.distance;
  }
}

TEST(Motion, StartAndStopAreEased) {
  pose start(MOTION_AXES, 0.0f), goal(MOTION_AXES, 0.0f);
  goal[0] = 90;
  motion_init(start.data());
  motion_move_to(goal.data(), kSpeed, kAccel);
  recorder r;
  r.start();
  r.run(300);
  float peak = r.peak_speed(0);
  EXPECT_LT(std::fabs(r.frame_velocity(1, 0)), 0.02f * peak);
  EXPECT_LT(std::fabs(r.frame_velocity(r.arrival_frame, 0)), 0.02f * peak);
  // The first frame of the move already moves (the first new pulse is written at once).
  EXPECT_GT(r.frames[1][0], 0.0f);
}

TEST(Motion, RetargetKeepsPositionAndVelocityContinuous) {
  pose start(MOTION_AXES, 0.0f), first(MOTION_AXES, 0.0f), second(MOTION_AXES, 0.0f);
  first[0] = 80;
  first[1] = 40;
  second[0] = -60;  // back the other way, mid-move
  second[1] = 70;
  motion_init(start.data());
  motion_move_to(first.data(), kSpeed, kAccel);
  recorder r;
  r.start();
  r.run(30);
  pose before = velocity();
  EXPECT_GT(before[0], 20.0f);
  motion_move_to(second.data(), kSpeed, kAccel);
  r.run(600);
  EXPECT_EQ(r.arrivals, 1);  // the first move never arrives, the second does
  for (int axis = 0; axis < 2; axis++) {
    EXPECT_LE(r.peak_accel(axis), kAccel * 1.02f) << axis;
    EXPECT_LE(r.peak_speed(axis), kSpeed * 1.001f) << axis;
    EXPECT_FLOAT_EQ(r.frames.back()[axis], second[axis]);
  }
}

TEST(Motion, LowerSpeedOnRetargetOnlySlowsDown) {
  pose start(MOTION_AXES, 0.0f), goal(MOTION_AXES, 0.0f);
  goal[0] = 170;
  motion_init(start.data());
  motion_move_to(goal.data(), 90, 180);
  recorder r;
  r.start();
  r.run(60);
  float fast = velocity()[0];  // the velocity the new plan starts from (the last step's)
  motion_move_to(goal.data(), 20, 180);
  size_t retarget = r.frames.size();
  r.run(1000);
  EXPECT_EQ(r.arrivals, 1);
  for (size_t k = retarget; k < r.frames.size(); k++) EXPECT_LE(r.frame_velocity(k, 0), fast * 1.001f);
  EXPECT_LE(r.peak_accel(0), 180 * 1.02f);
}

TEST(Motion, RandomRetargetsNeverBreakTheLimits) {
  std::mt19937 random(42);
  std::uniform_real_distribution<float> angle(-90, 90), limit(5, 400);
  for (int round = 0; round < 200; round++) {
    float speed = limit(random), accel = limit(random);
    pose start(MOTION_AXES);
    for (auto &a : start) a = angle(random);
    motion_init(start.data());
    recorder r;
    r.start();
    for (int moves = 0; moves < 6; moves++) {
      pose goal(MOTION_AXES);
      for (auto &a : goal) a = angle(random);
      motion_move_to(goal.data(), speed, accel);
      r.run(1 + random() % 60);
    }
    r.run(3000);
    ASSERT_FALSE(motion_busy()) << round;
    for (int axis = 0; axis < MOTION_AXES; axis++) {
      ASSERT_LE(r.peak_speed(axis), speed * 1.001f) << round << " axis " << axis;
      ASSERT_LE(r.peak_accel(axis), accel * 1.03f) << round << " axis " << axis;
    }
  }
}

TEST(Motion, StopFreezesAtOnce) {
  pose start(MOTION_AXES, 0.0f), goal(MOTION_AXES, 0.0f);
  goal[3] = 80;
  motion_init(start.data());
  motion_move_to(goal.data(), kSpeed, kAccel);
  recorder r;
  r.start();
  r.run(25);
  pose here = position();
  motion_stop();
  EXPECT_FALSE(motion_busy());
  r.run(50);
  EXPECT_EQ(r.arrivals, 0);
  EXPECT_EQ(position(), here);
  pose target(MOTION_AXES);
  motion_target(target.data());
  EXPECT_EQ(target, here);
}

TEST(Motion, StopBeforeThePlanStartsDropsTheMove) {
  pose start(MOTION_AXES, 1.0f), goal(MOTION_AXES, 50.0f);
  motion_init(start.data());
  motion_move_to(goal.data(), kSpeed, kAccel);
  motion_stop();
  recorder r;
  r.start();
  r.run(10);
  EXPECT_EQ(position(), start);
}

TEST(Motion, FollowedPathHandsItsVelocityToTheNextMove) {
  pose p(MOTION_AXES, 0.0f);
  motion_init(p.data());
  recorder r;
  r.start();
  for (int k = 0; k < 20; k++) {  // a steady 30 deg/s stream
    p[1] += 30.0f * MOTION_FRAME_S;
    motion_follow(p.data());
    EXPECT_TRUE(motion_busy());
    r.tick();
  }
  EXPECT_NEAR(velocity()[1], 30.0f, 1e-3);
  pose goal(MOTION_AXES, 0.0f);
  goal[1] = 40;
  motion_move_to(goal.data(), kSpeed, kAccel);
  r.tick();
  EXPECT_NEAR(r.frame_velocity(r.frames.size() - 1, 1), 30.0f, kAccel * MOTION_FRAME_S);
  r.run(500);
  EXPECT_EQ(r.arrivals, 1);
  EXPECT_FLOAT_EQ(position()[1], 40.0f);
}

TEST(Motion, StreamEndingGoesIdle) {
  pose p(MOTION_AXES, 0.0f);
  motion_init(p.data());
  p[0] = 1;
  motion_follow(p.data());
  motion_tick();
  motion_tick();  // no follow this frame
  EXPECT_FALSE(motion_busy());
  EXPECT_FLOAT_EQ(velocity()[0], 0.0f);
}

TEST(Motion, MoveToWhereItIsArrivesNextFrame) {
  pose p(MOTION_AXES, 3.0f);
  motion_init(p.data());
  motion_move_to(p.data(), kSpeed, kAccel);
  EXPECT_TRUE(motion_tick());
  EXPECT_FALSE(motion_tick());
}

TEST(Motion, PulsesNeverLeaveTheCalibratedRange) {
  std::mt19937 random(7);
  std::uniform_real_distribution<float> wide(-1e6f, 1e6f), rate(-50, 50), bound(300, 2700);
  const float specials[] = {NAN, INFINITY, -INFINITY, 1e30f, -1e30f, 0.0f};
  for (int round = 0; round < 100000; round++) {
    motion_servo servo;
    float a = bound(random), b = bound(random);
    servo.min = (int16_t)std::floor(std::min(a, b));
    servo.max = (int16_t)(std::floor(std::max(a, b)) + 1);
    servo.zero = (int16_t)bound(random);
    servo.us_deg = (int16_t)(rate(random) * 100);
    float angle = round % 10 == 0 ? specials[random() % 6] : wide(random) * (round % 3 == 0 ? 1e-4f : 1.0f);
    uint16_t pulse = motion_pulse_us(&servo, angle);
    ASSERT_GE(pulse, servo.min) << angle;
    ASSERT_LE(pulse, servo.max) << angle;
  }
  motion_servo servo = {1500, -1111, 500, 2500};
  EXPECT_EQ(motion_pulse_us(&servo, 0), 1500);
  EXPECT_EQ(motion_pulse_us(&servo, 45), 1000);
  EXPECT_EQ(motion_pulse_us(&servo, -90), 2500);
  EXPECT_EQ(motion_pulse_us(&servo, -120), 2500);
  EXPECT_EQ(motion_pulse_us(&servo, NAN), 500);
}

// A line's last frame takes the profile at 1 as the goal itself: it must be exactly 1.
TEST(Motion, EaseIsExactlyZeroAndOneAtItsEnds) {
  EXPECT_EQ(motion_ease(0.0f), 0.0f);
  EXPECT_EQ(motion_ease(1.0f), 1.0f);
  EXPECT_NEAR(motion_ease(0.5f), 0.5f, 1e-6f);
  float before = 0.0f;
  for (int k = 1; k <= 100; k++) {
    float share = motion_ease(k / 100.0f);
    EXPECT_GE(share, before) << k;
    before = share;
  }
}
