// Pick-and-place as a non-blocking sequence, advanced once per PWM frame:
//   open, hover, descend, close, lift, carry, lower, release, raise, home, done.
// The vertical steps (descend, lift, lower, raise) are straight Cartesian lines (line.h:
// a Jacobian step every frame); the others are joint moves.
// Every pose the pick needs is solved in pick_start(), before anything moves. Heights,
// plate, gripper angles, roll, home pose, speed and accel come from the settings, read
// as needed (they cannot change during a pick: `set` is refused while the arm moves).
#ifndef HUEPICK_PICK_H
#define HUEPICK_PICK_H

#include <stdint.h>

#include "kinematics.h"
#include "motion.h"

// The steps in order: X(ID, "word", action, gripper closed, line or move from, to)
// (pick.cpp reads the plan columns; poses are pick.cpp's pick_pose). A line holds the
// roll and gripper where the step before it left them, which its closed column repeats.
#define PICK_STEPS(X)                                      \
  X(OPEN, "open", GRIP, 0, OBJECT, OBJECT)                 \
  X(HOVER, "hover", MOVE, 0, OBJECT, HOVER)                \
  X(DESCEND, "descend", LINE, 0, HOVER, OBJECT)            \
  X(CLOSE, "close", GRIP, 1, OBJECT, OBJECT)               \
  X(LIFT, "lift", LINE, 1, OBJECT, HOVER)                  \
  X(CARRY, "carry", MOVE, 1, OBJECT, PLATE_HOVER)          \
  X(LOWER, "lower", LINE, 1, PLATE_HOVER, PLATE)           \
  X(RELEASE, "release", GRIP, 0, OBJECT, OBJECT)           \
  X(RAISE, "raise", LINE, 0, PLATE, PLATE_HOVER)           \
  X(HOME, "home", HOME, 0, OBJECT, OBJECT)

#define PICK_STEP_ENUM(id, word, action, closed, from, to) PICK_##id,
typedef enum : uint8_t {
  PICK_NONE = 0,  // no pick running / no new step this frame
  PICK_STEPS(PICK_STEP_ENUM)
  PICK_DONE,      // the last step ended: the pick is over
  PICK_ABORTED    // a line's IK failed mid-way: the arm halted there, the pick is over
} pick_step;
#undef PICK_STEP_ENUM

// Time the gripper gets after its move ends, to grip or let go for real.
#ifndef PICK_GRIP_DWELL_MS
#define PICK_GRIP_DWELL_MS 300
#endif
// The firmware's one point-to-point IK call (the move command uses it too): the solver of
// the `ik` setting from the arm's pose `now`, between the IK cycle marks, and never an OK
// with a non-finite angle.
kin_status pick_solve(const kin_geometry *geometry, const kin_target *target,
                      const kin_pose *now, kin_pose *pose);

// Validates every pose (object, hover, place, place hover) and the vertical lines between
// them (line_clear()), and starts the sequence: `object` and `place` are world points (x, y, z); the
// hover height is the setting's. Anything but KIN_OK means nothing was started; `path`
// then says whether the ends were reachable and a point between them was not. Not to be
// called while a pick runs (the controller answers `busy` first).
kin_status pick_start(const kin_geometry *geometry, const float object[3], const float place[3], bool *path);
// One frame: drives the motion module. Returns the step entered this frame, or PICK_NONE.
pick_step pick_tick(const kin_geometry *geometry);
void pick_abort(void);
bool pick_active(void);
pick_step pick_current(void);
const char *pick_step_name(pick_step step);  // flash string; of a step from PICK_OPEN to PICK_ABORTED

#endif
