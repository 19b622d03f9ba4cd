#include "pick.h"

#include <string.h>

#include "cyclemark.h"
#include "flashstr.h"
#include "line.h"
#include "motion.h"
#include "settings.h"

typedef enum : uint8_t { POSE_OBJECT = 0, POSE_HOVER, POSE_PLATE, POSE_PLATE_HOVER, POSE_COUNT } pick_pose;
typedef enum : uint8_t { ACTION_GRIP = 0, ACTION_MOVE, ACTION_LINE, ACTION_HOME } pick_action;

static kin_pose poses[POSE_COUNT];
static uint8_t step;
static uint8_t step_started;  // the step's action has been issued
static uint8_t frames;        // in the current step (the gripper's dwell)
static_assert(PICK_GRIP_DWELL_MS / MOTION_FRAME_MS < 255, "the dwell's frames fit a byte");

// The step words one after the other, in pick_step order from PICK_OPEN.
#define STEP_WORD(id, word, action, closed, from, to) word "\0"
static const char step_words[] FLASH_ATTR = PICK_STEPS(STEP_WORD) "done\0aborted";
#undef STEP_WORD

const char *pick_step_name(pick_step which) { return flash_word(step_words, which - PICK_OPEN); }

// Not a NaN nor an infinity: the exponent bits are not all set.
static bool finite(float value) {
  uint32_t bits;
  memcpy(&bits, &value, sizeof(bits));
  return (bits & 0x7F800000ul) != 0x7F800000ul;
}

// Out of line: one copy for the move command and the pick.
OUT_OF_LINE kin_status pick_solve(const kin_geometry *geometry, const kin_target *target,
                                                const kin_pose *now, kin_pose *pose) {
  CYCLE_MARK_BEGIN(CYCLE_MARK_IK);
  kin_solver solver = *settings_raw(SETTING_IK) ? KIN_SOLVER_JACOBIAN : KIN_SOLVER_CLOSED;
  kin_status status = kin_move_from(solver, geometry, target, now, pose);
  CYCLE_MARK_END(CYCLE_MARK_IK);
  if (status != KIN_OK) return status;
  const float *value = &pose->base;  // base, then the joints
  for (uint8_t i = 0; i < 1 + KIN_JOINTS; i++) {
    if (!finite(value[i])) return KIN_NOT_CONVERGED;
  }
  return KIN_OK;
}

// The pose for the tip at `xy` and height `z`, warm-started from `warm`. No
// pitch asked: the solver takes the settings' pitch (the geometry's default_pitch) as a
// preference, and where straight down is out of the joints' reach (the hover points,
// often) it tilts the gripper instead of refusing.
OUT_OF_LINE static kin_status solve(const kin_geometry *geometry, const float xy[2], float z,
                                    const kin_pose *warm, kin_pose *pose) {
  kin_target target;
  memcpy(&target.x, xy, 2 * sizeof(float));
  target.z = z;
  target.has_pitch = 0;  // target.pitch is then not read
  return pick_solve(geometry, &target, warm, pose);
}

// Whether the vertical line from pose `from` down or up to pose `to` can be followed.
static bool line_is_clear(const kin_geometry *geometry, uint8_t from, uint8_t to) {
  kin_tip goal;
  kin_tip_of(geometry, &poses[to], &goal);
  return line_clear(geometry, &poses[from], &goal);
}

kin_status pick_start(const kin_geometry *geometry, const float object[3], const float place[3], bool *path) {
  *path = false;
  // Solved straight into place (no pick runs, see pick.h): no second set on the stack.
  step = PICK_NONE;
  // Each pose warm-starts from the one solved before it; the first from the arm's pose,
  // put in the hover slot, which is solved only later.
  line_pose_of(motion_positions(), &poses[POSE_HOVER]);
  float hover_z = settings_get(SETTING_HOVER_Z);
  kin_status status = solve(geometry, object, object[2], &poses[POSE_HOVER], &poses[POSE_OBJECT]);
  if (status == KIN_OK) status = solve(geometry, object, hover_z, &poses[POSE_OBJECT], &poses[POSE_HOVER]);
  if (status == KIN_OK) status = solve(geometry, place, hover_z, &poses[POSE_HOVER], &poses[POSE_PLATE_HOVER]);
  if (status == KIN_OK) status = solve(geometry, place, place[2], &poses[POSE_PLATE_HOVER], &poses[POSE_PLATE]);
  if (status != KIN_OK) return status;
  // The lines checked: the descent (the lift goes back along it) and the lowering onto the
  // place (the raise, back).
  if (!line_is_clear(geometry, POSE_HOVER, POSE_OBJECT) || !line_is_clear(geometry, POSE_PLATE_HOVER, POSE_PLATE)) {
    *path = true;
    return KIN_NOT_CONVERGED;
  }
  step = PICK_OPEN;
  step_started = 0;
  return KIN_OK;
}

void pick_abort(void) {
  step = PICK_NONE;
  line_stop();
}
bool pick_active(void) { return step != PICK_NONE; }
pick_step pick_current(void) { return (pick_step)step; }

// What each step does, one byte each, indexed by step - PICK_OPEN:
// closed << 6 | from << 4 | to << 2 | action  (poses: lines from -> to, moves to);
// the action, read most, in the low bits: one AND to get it.
#define STEP_PLAN(id, word, action, closed, from, to) \
  (uint8_t)((closed) << 6 | POSE_##from << 4 | POSE_##to << 2 | ACTION_##action),
static const uint8_t step_plans[PICK_HOME - PICK_OPEN + 1] FLASH_ATTR = {PICK_STEPS(STEP_PLAN)};
#undef STEP_PLAN

OUT_OF_LINE static uint8_t current_plan(void) { return flash_byte(&step_plans[step - PICK_OPEN]); }
#define PLAN_ACTION(plan) ((plan) & 3)
#define PLAN_TO(plan) (((plan) >> 2) & 3)
#define PLAN_FROM(plan) (((plan) >> 4) & 3)
#define PLAN_CLOSED(plan) (((plan) & 0x40) != 0)

// The roll and gripper axes of a step: the roll held, the gripper open or closed.
OUT_OF_LINE static void wrist_axes(float axes[MOTION_AXES], uint8_t plan) {
  axes[MOTION_ROLL] = settings_get(SETTING_ROLL);
  axes[MOTION_GRIP] = settings_get(PLAN_CLOSED(plan) ? SETTING_GRIP_CLOSED : SETTING_GRIP_OPEN);
}

// How a step's frame went.
typedef enum : uint8_t { STEP_GOING = 0, STEP_FINISHED, STEP_FAILED } step_outcome;

// One frame along the vertical line. A frame that cannot keep the tip on the line halts
// the arm where it is: it never skips to a later pose.
static step_outcome follow_line(const kin_geometry *geometry) {
  line_outcome outcome = line_tick(geometry);
  return outcome == LINE_FAILED ? STEP_FAILED : outcome == LINE_DONE ? STEP_FINISHED : STEP_GOING;
}

// A step's first frame: a line takes its first point; a joint move is planned, and this
// frame's motion tick takes its first step.
static step_outcome begin_step(const kin_geometry *geometry, uint8_t plan) {
  uint8_t action = PLAN_ACTION(plan);
  const kin_pose *to = &poses[PLAN_TO(plan)];
  if (action == ACTION_LINE) {
    kin_pose now;
    line_pose_of(motion_positions(), &now);
    kin_tip goal;
    kin_tip_of(geometry, to, &goal);
    line_start(geometry, &now, &goal, to, settings_get(SETTING_SPEED), settings_get(SETTING_ACCEL));
    return follow_line(geometry) == STEP_FAILED ? STEP_FAILED : STEP_GOING;
  }
  // The arm axes: where it was heading (grip), a solved pose, or the home pose.
  float axes[MOTION_AXES];
  motion_target(axes);
  if (action == ACTION_MOVE) {
    line_axes_of(to, axes);
  } else if (action == ACTION_HOME) {
    settings_get_run(SETTING_HOME_BASE, 4, axes);
  }
  wrist_axes(axes, plan);
  motion_move_to(axes, settings_get(SETTING_SPEED), settings_get(SETTING_ACCEL));
  return STEP_GOING;
}

// One frame of the running step.
static step_outcome run_step(const kin_geometry *geometry, uint8_t plan) {
  uint8_t action = PLAN_ACTION(plan);
  if (action == ACTION_LINE) return follow_line(geometry);
  if (motion_busy()) return STEP_GOING;
  return action != ACTION_GRIP || ++frames >= PICK_GRIP_DWELL_MS / MOTION_FRAME_MS ? STEP_FINISHED : STEP_GOING;
}

pick_step pick_tick(const kin_geometry *geometry) {
  if (step == PICK_NONE) return PICK_NONE;
  step_outcome outcome = STEP_FINISHED;
  if (step_started) {
    // The next step begins in the same frame, so the arm never idles between steps.
    outcome = run_step(geometry, current_plan());
    if (outcome == STEP_GOING) return PICK_NONE;
    if (outcome == STEP_FINISHED) step++;
  }
  step_started = 1;
  frames = 0;
  if (outcome == STEP_FINISHED && step != PICK_DONE) outcome = begin_step(geometry, current_plan());
  if (outcome == STEP_FAILED || step == PICK_DONE) {
    step = PICK_NONE;
    return outcome == STEP_FAILED ? PICK_ABORTED : PICK_DONE;
  }
  return (pick_step)step;
}
