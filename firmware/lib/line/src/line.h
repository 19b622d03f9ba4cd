// Straight-line Cartesian motion of the gripper tip: jog, a move with "line":true and the
// pick's vertical descents and lifts. The tip follows a minimum-jerk profile along the
// segment from where it starts to the goal, pitch interpolated; every PWM frame maps the
// profile's next point to joint angles by the damped Jacobian pseudo-inverse (kin_line_step),
// from the arm's pose of the frame before, so a frame's error never adds up, and the last
// frame ends on the goal. A line starts from rest.
#ifndef HUEPICK_LINE_H
#define HUEPICK_LINE_H

#include <stdint.h>

#include "kinematics.h"
#include "motion.h"

// line_clear() follows a line before it starts in steps of at most this many mm and
// degrees of pitch; a point between two checked ones still out of reach ends the line
// there (LINE_FAILED).
#ifndef LINE_CHECK_STEP_MM
#define LINE_CHECK_STEP_MM 10.0f
#endif
#ifndef LINE_CHECK_STEP_DEG
#define LINE_CHECK_STEP_DEG 2.5f
#endif
// Shortest line (s); longer ones are paced by the speed and acceleration limits.
#ifndef LINE_MIN_S
#define LINE_MIN_S 0.4f
#endif

// The arm's pose as motion axes (base, shoulder, elbow, wrist first) and back; the
// other axes are left as they are.
void line_pose_of(const float axes[MOTION_AXES], kin_pose *pose);
void line_axes_of(const kin_pose *pose, float axes[MOTION_AXES]);

// Whether the straight line from the tip of `from` to `goal` (a point within reach) can be
// followed: it is followed through in Jacobian steps (kin_line_step) from `from`, on the
// arm's elbow side, each step from where the one before ended, the last onto the goal.
bool line_clear(const kin_geometry *geometry, const kin_pose *from, const kin_tip *goal);

// Starts the line from the tip of `from` (the arm's pose, at rest) to `goal`, whose pose
// is `end`; its duration is the one a joint move from `from` to `end`
// takes at these limits (deg/s, deg/s^2), with room for the path's curvature.
void line_start(const kin_geometry *geometry, const kin_pose *from, const kin_tip *goal, const kin_pose *end,
                float speed, float accel);

typedef enum : uint8_t {
  LINE_GOING = 0,  // the arm follows this frame's point
  LINE_DONE,       // the arm is at rest on the goal: the line is over
  LINE_FAILED      // the frame could not keep the tip on the line: the arm halted, the line is over
} line_outcome;

// One frame: the arm axes (base, shoulder, elbow, wrist) for this frame's point, from the
// arm's current pose, to the motion module to follow; the roll and gripper hold their
// targets.
line_outcome line_tick(const kin_geometry *geometry);
void line_stop(void);
bool line_active(void);

#endif
