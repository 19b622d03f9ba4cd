#include "line.h"

#include <math.h>

#include "flashstr.h"

static struct {
  kin_tip start;    // the tip where the line begins: x, y, z (mm), pitch (deg)
  float along[4];   // goal - start, the pitch the short way round
  uint16_t frames;  // of the line so far
  uint16_t total;   // frames of the whole line
  uint8_t active;
} line;

void line_pose_of(const float axes[MOTION_AXES], kin_pose *pose) {
  pose->base = axes[0];
  for (uint8_t j = 0; j < KIN_JOINTS; j++) pose->joint[j] = axes[1 + j];
}

void line_axes_of(const kin_pose *pose, float axes[MOTION_AXES]) {
  axes[0] = pose->base;
  for (uint8_t j = 0; j < KIN_JOINTS; j++) axes[1 + j] = pose->joint[j];
}

// A tip's x, y, z and pitch as an array (kinematics.h holds the layout).
static const float *tip_values(const kin_tip *tip) { return &tip->x; }

// The line from the tip of `from` to `goal` into line.start and line.along.
OUT_OF_LINE static void aim(const kin_geometry *geometry, const kin_pose *from, const kin_tip *goal) {
  kin_tip_of(geometry, from, &line.start);
  for (uint8_t k = 0; k < 4; k++) line.along[k] = tip_values(goal)[k] - tip_values(&line.start)[k];
  line.along[3] = kin_wrap(line.along[3], 180.0f);  // the short way round
}

// One Jacobian step from `now` onto the line's point at `share` of it (0: the start, 1: the goal).
OUT_OF_LINE static kin_status step_to(const kin_geometry *geometry, const kin_pose *now, float share,
                                      kin_pose *next) {
  kin_tip point;
  float *values = &point.x;  // x, y, z, pitch, as tip_values() reads them
  for (uint8_t k = 0; k < 4; k++) values[k] = tip_values(&line.start)[k] + line.along[k] * share;
  return kin_line_step(geometry, now, &point, next);
}

bool line_clear(const kin_geometry *geometry, const kin_pose *from, const kin_tip *goal) {
  aim(geometry, from, goal);
  float squares = 0.0f;
  for (uint8_t k = 0; k < 3; k++) squares += line.along[k] * line.along[k];
  float steps = ceilf(motion_larger(sqrtf(squares) * (1.0f / LINE_CHECK_STEP_MM), fabsf(line.along[3]) * (1.0f / LINE_CHECK_STEP_DEG)));
  // Both ends are within reach, so a line is at most the reach's diameter long (300 steps
  // with the longest links the settings take) and turns at most half a turn (72).
  kin_pose pose = *from;
  for (uint16_t step = 1; step <= (uint16_t)steps; step++) {
    if (step_to(geometry, &pose, step / steps, &pose) != KIN_OK) return false;
  }
  return true;
}

void line_start(const kin_geometry *geometry, const kin_pose *from, const kin_tip *goal, const kin_pose *end,
                float speed, float accel) {
  aim(geometry, from, goal);
  const float *a = &from->base, *b = &end->base;
  float distance = 0.0f;
  for (uint8_t j = 0; j < 4; j++) distance = motion_larger(fabsf(b[j] - a[j]), distance);
  // 1.3846 times the joint distance: the acceleration's room of 8 D/T^2 against 5.77 (and
  // 2.6 D/T against 1.875 for the speed), for the joints' path along a Cartesian line.
  float duration = motion_rest_duration(1.3846f * distance, speed, accel);
  line.total = (uint16_t)ceilf(motion_larger(duration, LINE_MIN_S) / MOTION_FRAME_S);
  line.frames = 0;
  line.active = 1;
}

line_outcome line_tick(const kin_geometry *geometry) {
  kin_pose pose;  // the arm's now, this frame's after the step
  line_pose_of(motion_positions(), &pose);
  bool last = ++line.frames >= line.total;
  // This frame's point: the minimum-jerk profile's share of the line; the last frame's
  // share is exactly 1 (the profile at 1 is 1 in float too): the goal.
  float share = motion_ease((float)line.frames / (float)line.total);
  line_outcome outcome = LINE_FAILED;
  if (step_to(geometry, &pose, share, &pose) == KIN_OK) {
    float axes[MOTION_AXES];
    motion_target(axes);  // the roll and gripper hold
    line_axes_of(&pose, axes);
    motion_follow(axes);
    if (!last) return LINE_GOING;
    outcome = LINE_DONE;
  }
  // Over, on the goal or where the frame failed: at rest there.
  line.active = 0;
  motion_stop();
  return outcome;
}

void line_stop(void) { line.active = 0; }
bool line_active(void) { return line.active != 0; }
