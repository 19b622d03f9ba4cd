#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <string>
#include <vector>

#include "kinematics.h"
#include "line.h"
#include "motion.h"
#include "pick.h"
#include "settings.h"

namespace {

class Pick : public ::testing::Test {
 protected:
  kin_geometry geometry;
  std::vector<std::vector<float>> frames;  // motion position after every tick
  std::vector<pick_step> steps_at;         // pick_current() at every tick

  // The pick reads its heights, plate, gripper and home pose from the settings; the
  // defaults are hover 60, plate (60, -150, 20), gripper 60/0, home (0, 0, 60, 60).
  void SetUp() override {
    settings_load_defaults();
    kin_default_geometry(&geometry);
    float start[MOTION_AXES] = {0, 0, 60, 60, 0, 0};
    motion_init(start);
    pick_abort();
  }

  // A pick of the object at (x, y, z) to plate 1.
  kin_status start(float x, float y, float z) {
    const float object[3] = {x, y, z};
    const float place[3] = {settings_get(SETTING_PLATE_X), settings_get(SETTING_PLATE_Y), settings_get(SETTING_PLATE_Z)};
    bool path;
    kin_status status = pick_start(&geometry, object, place, &path);
    EXPECT_EQ(path, false) << "a pick refused for its path";
    return status;
  }

  void set(setting_key key, float value) {
    settings_change change = {key, value};
    ASSERT_TRUE(settings_apply(&change, 1));
  }

  std::vector<pick_step> run(int max_frames) {
    std::vector<pick_step> events;
    for (int frame = 0; frame < max_frames && pick_active(); frame++) {
      pick_step step = pick_tick(&geometry);
      if (step != PICK_NONE) events.push_back(step);
      motion_tick();
      std::vector<float> axes(MOTION_AXES);
      motion_position(axes.data());
      frames.push_back(axes);
      steps_at.push_back(pick_active() ? pick_current() : PICK_NONE);
    }
    return events;
  }

  void tip(const std::vector<float> &axes, float *x, float *y, float *z) {
    kin_pose pose;
    pose.base = axes[0];
    for (int j = 0; j < KIN_JOINTS; j++) pose.joint[j] = axes[1 + j];
    kin_world_fk(&geometry, &pose, x, y, z);
  }
};

}  // namespace

TEST_F(Pick, RunsEveryStepInOrder) {
  ASSERT_EQ(start(120, 80, 15), KIN_OK);
  EXPECT_TRUE(pick_active());
  std::vector<pick_step> events = run(5000);
  std::vector<pick_step> expected = {PICK_OPEN, PICK_HOVER, PICK_DESCEND, PICK_CLOSE,
                                     PICK_LIFT, PICK_CARRY, PICK_LOWER,   PICK_RELEASE,
                                     PICK_RAISE, PICK_HOME, PICK_DONE};
  EXPECT_EQ(events, expected);
  EXPECT_FALSE(pick_active());
  std::vector<float> end = frames.back();
  const float home[] = {0, 0, 60, 60, 0, 60};
  for (int axis = 0; axis < MOTION_AXES; axis++) EXPECT_NEAR(end[axis], home[axis], 1e-3) << axis;
  std::vector<std::string> names;
  for (pick_step step : events) names.push_back(pick_step_name(step));
  EXPECT_EQ(names, (std::vector<std::string>{"open", "hover", "descend", "close", "lift", "carry",
                                             "lower", "release", "raise", "home", "done"}));
}

TEST_F(Pick, VerticalStepsAreStraightLines) {
  ASSERT_EQ(start(120, 80, 15), KIN_OK);
  run(5000);
  int checked = 0;
  for (size_t k = 0; k < frames.size(); k++) {
    pick_step step = steps_at[k];
    bool at_object = step == PICK_DESCEND || step == PICK_LIFT;
    bool at_plate = step == PICK_LOWER || step == PICK_RAISE;
    if (!at_object && !at_plate) continue;
    float x, y, z;
    tip(frames[k], &x, &y, &z);
    EXPECT_NEAR(x, at_object ? 120 : 60, 0.5) << k;
    EXPECT_NEAR(y, at_object ? 80 : -150, 0.5) << k;
    EXPECT_GE(z, (at_object ? 15 : 20) - 1.0) << k;
    EXPECT_LE(z, 60 + 1.0) << k;
    checked++;
  }
  EXPECT_GT(checked, 40);
}

TEST_F(Pick, GripperClosesOnTheObjectAndOpensOnThePlate) {
  ASSERT_EQ(start(120, 80, 15), KIN_OK);
  run(5000);
  for (size_t k = 0; k < frames.size(); k++) {
    if (steps_at[k] == PICK_LIFT || steps_at[k] == PICK_CARRY || steps_at[k] == PICK_LOWER) {
      EXPECT_FLOAT_EQ(frames[k][5], 0.0f) << k;
    }
    if (steps_at[k] == PICK_DESCEND || steps_at[k] == PICK_RAISE || steps_at[k] == PICK_HOVER) {
      EXPECT_FLOAT_EQ(frames[k][5], 60.0f) << k;
    }
  }
}

TEST_F(Pick, JointMotionStaysNearTheLimits) {
  ASSERT_EQ(start(150, -60, 15), KIN_OK);
  run(5000);
  for (size_t k = 1; k < frames.size(); k++) {
    for (int axis = 0; axis < MOTION_AXES; axis++) {
      float speed = std::fabs(frames[k][axis] - frames[k - 1][axis]) / MOTION_FRAME_S;
      ASSERT_LE(speed, 90.0f * 1.1f) << "frame " << k << " axis " << axis;
    }
  }
}

TEST_F(Pick, UnreachablePicksMoveNothing) {
  EXPECT_EQ(start(900, 0, 15), KIN_TOO_FAR);
  EXPECT_FALSE(pick_active());
  EXPECT_FALSE(motion_busy());
  EXPECT_EQ(start(120, 80, -5), KIN_BELOW_TABLE);
  EXPECT_FALSE(pick_active());
  set(SETTING_PLATE_X, 1000);  // the object is fine, the plate is not
  EXPECT_NE(start(120, 80, 15), KIN_OK);
  EXPECT_FALSE(pick_active());
  set(SETTING_PLATE_X, 60);
  set(SETTING_HOVER_Z, 400);  // hover out of reach
  EXPECT_NE(start(120, 80, 15), KIN_OK);
  EXPECT_FALSE(pick_active());
  EXPECT_EQ(pick_tick(&geometry), PICK_NONE);
  EXPECT_FALSE(motion_busy());
}

TEST_F(Pick, AbortEndsTheSequenceAnywhere) {
  for (int stop_after = 1; stop_after < 400; stop_after += 37) {
    SetUp();
    ASSERT_EQ(start(120, 80, 15), KIN_OK);
    run(stop_after);
    pick_abort();
    motion_stop();
    EXPECT_FALSE(pick_active());
    EXPECT_EQ(pick_tick(&geometry), PICK_NONE);
    std::vector<float> here(MOTION_AXES), later(MOTION_AXES);
    motion_position(here.data());
    for (int i = 0; i < 20; i++) motion_tick();
    motion_position(later.data());
    EXPECT_EQ(here, later);
  }
}

// With hover_z 130, the descent at 95 mm from the base crosses the hole near the shoulder:
// both ends are reachable, a point between is not. The pick is refused for its path
// before anything moves.
TEST_F(Pick, ALineThroughTheInnerHoleIsRefusedBeforeItStarts) {
  set(SETTING_HOVER_Z, 130);
  const float object[3] = {95, 0, 15};
  const float place[3] = {60, -150, 20};
  bool path = false;
  EXPECT_NE(pick_start(&geometry, object, place, &path), KIN_OK);
  EXPECT_TRUE(path);
  EXPECT_FALSE(pick_active());
  // The same ends, each alone, are reachable from where the arm is.
  kin_pose arm;
  line_pose_of(motion_positions(), &arm);
  kin_target target = {95, 0, 15, 0, 0};
  kin_pose pose;
  EXPECT_EQ(pick_solve(&geometry, &target, &arm, &pose), KIN_OK);
  target.z = 130;
  EXPECT_EQ(pick_solve(&geometry, &target, &arm, &pose), KIN_OK);
}

// A frame of a line whose IK fails (a point between two checked ones; here the joint
// limits narrowed under a running pick) ends the pick there, aborted, with the arm
// halted where the last solved frame left it: never a jump to a later pose.
TEST_F(Pick, AFrameWhoseIkFailsAbortsWithoutAJump) {
  ASSERT_EQ(start(120, 80, 15), KIN_OK);
  std::vector<pick_step> events;
  while (pick_active() && pick_current() != PICK_DESCEND) {
    pick_step step = pick_tick(&geometry);
    if (step != PICK_NONE) events.push_back(step);
    motion_tick();
  }
  std::vector<float> before(MOTION_AXES);
  motion_position(before.data());
  kin_geometry narrowed = geometry;
  narrowed.joint_max[0] = narrowed.joint_min[0] + 1.0f;  // the shoulder can no longer follow
  pick_step step = PICK_NONE;
  for (int frame = 0; frame < 10 && step == PICK_NONE; frame++) {
    step = pick_tick(&narrowed);
    motion_tick();
  }
  EXPECT_EQ(step, PICK_ABORTED);
  EXPECT_STREQ(pick_step_name(PICK_ABORTED), "aborted");
  EXPECT_FALSE(pick_active());
  EXPECT_FALSE(motion_busy());
  std::vector<float> after(MOTION_AXES);
  motion_position(after.data());
  for (int axis = 0; axis < 4; axis++) EXPECT_LE(std::fabs(after[axis] - before[axis]), 3.0f) << axis;
}
