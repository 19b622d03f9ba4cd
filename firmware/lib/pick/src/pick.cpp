#include "pick.h"

#include <math.h>
#include <stddef.h>
#include <string.h>

#include "cyclemark.h"
#include "flashstr.h"
#include "motion.h"
#include "settings.h"

static_assert(sizeof(kin_pose) == 4 * sizeof(float), "a kin_pose is the first four motion axes");

typedef enum : uint8_t { POSE_OBJECT = 0, POSE_HOVER, POSE_PLATE, POSE_PLATE_HOVER, POSE_COUNT } pick_pose;

static kin_pose poses[POSE_COUNT];
static uint8_t step;
static uint8_t step_started;  // the step's action has been issued
static uint16_t frames;       // in the current step (dwell, line progress)
static uint16_t line_frames;  // length of the current line

// The step words one after the other, in pick_step order from PICK_OPEN.
static const char step_words[] FLASH_ATTR =
    "open\0hover\0descend\0close\0lift\0carry\0lower\0release\0raise\0home\0done";

const char *pick_step_name(pick_step which) { return flash_word(step_words, which - PICK_OPEN); }

// Not a NaN nor an infinity: the exponent bits are not all set.
static bool finite(float value) {
  uint32_t bits;
  memcpy(&bits, &value, sizeof(bits));
  return (bits & 0x7F800000ul) != 0x7F800000ul;
}

// Out of line: one copy for the move command and the pick (LTO copied it into both).
__attribute__((noinline)) kin_status pick_solve(const kin_geometry *geometry, const kin_target *target,
                                                const kin_pose *warm, kin_result *result) {
  CYCLE_MARK_BEGIN(CYCLE_MARK_IK);
  kin_status status = PICK_KIN_SOLVE(geometry, target, warm, result);
  CYCLE_MARK_END(CYCLE_MARK_IK);
  if (status != KIN_OK) return status;
  // pose (base, 3 joints) and pitch are consecutive floats of kin_result
  static_assert(offsetof(kin_result, pitch) == offsetof(kin_result, pose) + sizeof(kin_pose),
                "kin_result: pitch follows pose");
  const float *value = &result->pose.base;
  for (uint8_t i = 0; i < 5; i++) {
    if (!finite(value[i])) return KIN_NOT_CONVERGED;
  }
  return KIN_OK;
}

// The Cartesian point of a pose the pick needs (see pick_pose): per coordinate a
// setting, or the object's own coordinate (OBJECT).
#define OBJECT SETTING_NONE
static const uint8_t pose_points[POSE_COUNT][3] FLASH_ATTR = {
    {OBJECT, OBJECT, OBJECT},                             // object
    {OBJECT, OBJECT, SETTING_HOVER_Z},                    // hover
    {SETTING_PLATE_X, SETTING_PLATE_Y, SETTING_PLATE_Z},  // plate
    {SETTING_PLATE_X, SETTING_PLATE_Y, SETTING_HOVER_Z},  // plate hover
};
static float object[3];  // x, y, grasp z
static_assert(offsetof(kin_target, z) == offsetof(kin_target, x) + 2 * sizeof(float), "kin_target: x, y, z");

// Coordinate i (x, y, z) of a pose's point.
__attribute__((noinline)) static float coordinate(uint8_t which, uint8_t i) {
  uint8_t key = flash_byte(&pose_points[which][i]);
  return key == OBJECT ? object[i] : settings_get((setting_key)key);
}

static void point_of(uint8_t which, kin_target *target) {
  float *point = &target->x;  // x, y, z: consecutive floats
  for (uint8_t i = 0; i < 3; i++) point[i] = coordinate(which, i);
}

// No pitch asked: the solver takes the settings' pitch (the geometry's default_pitch) as
// a preference, and where straight down is out of the joints' reach (the hover points,
// often) it tilts the gripper instead of refusing.
// Out of line: a kin_result on the stack only here.
__attribute__((noinline)) static kin_status solve(const kin_geometry *geometry, kin_target *target,
                                                  const kin_pose *warm, kin_pose *pose) {
  target->has_pitch = 0;  // target->pitch is then not read
  kin_result result;
  kin_status status = pick_solve(geometry, target, warm, &result);
  if (status == KIN_OK) *pose = result.pose;
  return status;
}

// Solve order: each pose warm-starts from the one before (the first from the arm).
static const uint8_t solve_order[POSE_COUNT] FLASH_ATTR = {POSE_OBJECT, POSE_HOVER, POSE_PLATE_HOVER,
                                                           POSE_PLATE};

kin_status pick_start(const kin_geometry *geometry, float x, float y, float grasp_z) {
  // Solved straight into place (no pick runs, see pick.h): no second set on the stack.
  step = PICK_NONE;
  object[0] = x;
  object[1] = y;
  object[2] = grasp_z;
  // The arm's pose warm-starts the first solve from the hover slot, solved only later.
  memcpy(&poses[POSE_HOVER], motion_positions(), sizeof(kin_pose));
  const kin_pose *last = &poses[POSE_HOVER];
  for (uint8_t i = 0; i < POSE_COUNT; i++) {
    uint8_t which = flash_byte(&solve_order[i]);
    kin_target target;
    point_of(which, &target);
    kin_status status = solve(geometry, &target, last, &poses[which]);
    if (status != KIN_OK) return status;
    last = &poses[which];
  }
  step = PICK_OPEN;
  step_started = 0;
  return KIN_OK;
}

void pick_abort(void) { step = PICK_NONE; }
bool pick_active(void) { return step != PICK_NONE; }
pick_step pick_current(void) { return (pick_step)step; }

// What each step does, one byte each, indexed by step - PICK_OPEN:
// closed << 6 | from << 4 | to << 2 | action  (poses: lines from -> to, moves to);
// the action, read most, in the low bits: one AND to get it.
#define ACTION_GRIP 0
#define ACTION_MOVE 1
#define ACTION_LINE 2
#define ACTION_HOME 3
#define PLAN(action, closed, from, to) (uint8_t)((closed) << 6 | (from) << 4 | (to) << 2 | (action))
static const uint8_t step_plans[PICK_HOME - PICK_OPEN + 1] FLASH_ATTR = {
    PLAN(ACTION_GRIP, 0, 0, 0),                          // open
    PLAN(ACTION_MOVE, 0, 0, POSE_HOVER),                 // hover
    PLAN(ACTION_LINE, 0, POSE_HOVER, POSE_OBJECT),       // descend
    PLAN(ACTION_GRIP, 1, 0, 0),                          // close
    PLAN(ACTION_LINE, 1, POSE_OBJECT, POSE_HOVER),       // lift
    PLAN(ACTION_MOVE, 1, 0, POSE_PLATE_HOVER),           // carry
    PLAN(ACTION_LINE, 1, POSE_PLATE_HOVER, POSE_PLATE),  // lower
    PLAN(ACTION_GRIP, 0, 0, 0),                          // release
    PLAN(ACTION_LINE, 0, POSE_PLATE, POSE_PLATE_HOVER),  // raise
    PLAN(ACTION_HOME, 0, 0, 0),                          // home
};

static uint8_t current_plan(void) { return flash_byte(&step_plans[step - PICK_OPEN]); }
#define PLAN_ACTION(plan) ((plan) & 3)
#define PLAN_TO(plan) (((plan) >> 2) & 3)
#define PLAN_FROM(plan) (((plan) >> 4) & 3)
#define PLAN_CLOSED(plan) (((plan) & 0x40) != 0)

// Frames for a Cartesian line between two solved poses: a joint move's over the largest
// joint distance, with room for the path's curvature.
static void start_line(const kin_pose *from, const kin_pose *to) {
  const float *a = &from->base, *b = &to->base;
  float distance = 0.0f;
  for (uint8_t j = 0; j < 4; j++) distance = motion_larger(fabsf(b[j] - a[j]), distance);
  // 1.3846 times the distance: the acceleration's room of 8 D/T^2 against 5.77 (and 2.6 D/T
  // against 1.875 for the speed), for the path's curvature.
  float duration = motion_rest_duration(1.3846f * distance, settings_get(SETTING_SPEED), settings_get(SETTING_ACCEL));
  line_frames = (uint16_t)ceilf(motion_larger(duration, PICK_LINE_MIN_S) / MOTION_FRAME_S);
}

// The roll and gripper axes of a step: the roll held, the gripper open or closed.
__attribute__((noinline)) static void wrist_axes(float axes[MOTION_AXES], uint8_t plan) {
  axes[4] = settings_get(SETTING_ROLL);
  axes[5] = settings_get(PLAN_CLOSED(plan) ? SETTING_GRIP_CLOSED : SETTING_GRIP_OPEN);
}

// One frame along the vertical line: the IK of this frame's point on a minimum-jerk
// profile, warm from the arm's pose; true on the frame it ends.
static bool follow_line(const kin_geometry *geometry, uint8_t plan) {
  union {  // a kin_pose is the first four axes
    kin_pose pose;
    float axes[MOTION_AXES];
  } frame;
  float *axes = frame.axes;
  bool last = ++frames >= line_frames;
  if (last) {
    frame.pose = poses[PLAN_TO(plan)];
  } else {
    motion_position(axes);
    float u = (float)frames / (float)line_frames;
    float s = motion_ease(u);
    kin_target target;
    point_of(PLAN_FROM(plan), &target);  // the line is vertical: same x, y at both ends
    target.z += (coordinate(PLAN_TO(plan), 2) - target.z) * s;
    // Both ends are valid; on a rare failure in between the arm keeps this frame's pose.
    solve(geometry, &target, &frame.pose, &frame.pose);
  }
  wrist_axes(axes, plan);
  motion_follow(axes);
  return last;
}

// A step's first frame: a line takes its first point; a joint move is planned, and this
// frame's motion tick takes its first step.
static void begin_step(const kin_geometry *geometry, uint8_t plan) {
  uint8_t action = PLAN_ACTION(plan);
  if (action == ACTION_LINE) {
    start_line(&poses[PLAN_FROM(plan)], &poses[PLAN_TO(plan)]);
    follow_line(geometry, plan);
    return;
  }
  // The arm axes: where it was heading (grip), a solved pose, or the home pose.
  float axes[MOTION_AXES];
  motion_target(axes);
  if (action == ACTION_MOVE) {
    memcpy(axes, &poses[PLAN_TO(plan)], sizeof(kin_pose));  // base, then the joints
  } else if (action == ACTION_HOME) {
    settings_get_run(SETTING_HOME_BASE, 4, axes);
  }
  wrist_axes(axes, plan);
  motion_move_to(axes, settings_get(SETTING_SPEED), settings_get(SETTING_ACCEL));
}

// One frame of the running step; true when it is finished.
static bool run_step(const kin_geometry *geometry, uint8_t plan) {
  uint8_t action = PLAN_ACTION(plan);
  if (action == ACTION_LINE) return follow_line(geometry, plan);
  if (motion_busy()) return false;
  return action != ACTION_GRIP || ++frames >= PICK_GRIP_DWELL_MS / MOTION_FRAME_MS;
}

pick_step pick_tick(const kin_geometry *geometry) {
  if (step == PICK_NONE) return PICK_NONE;
  if (step_started) {
    // The next step begins in the same frame, so the arm never idles between steps.
    if (!run_step(geometry, current_plan())) return PICK_NONE;
    step++;
  }
  step_started = 1;
  frames = 0;
  if (step == PICK_DONE) {
    step = PICK_NONE;
    return PICK_DONE;
  }
  begin_step(geometry, current_plan());
  return (pick_step)step;
}
