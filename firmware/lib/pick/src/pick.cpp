#include "pick.h"

#include <math.h>
#include <string.h>

#include "cyclemark.h"
#include "flashstr.h"
#include "motion.h"
#include "settings.h"

static_assert(sizeof(kin_pose) == 4 * sizeof(float), "a kin_pose is the first four motion axes");

typedef enum : uint8_t { POSE_OBJECT = 0, POSE_HOVER, POSE_PLATE, POSE_PLATE_HOVER, POSE_COUNT } pick_pose;

static kin_pose poses[POSE_COUNT];
static float object_x, object_y, object_z;
static uint8_t step;
static uint8_t step_started;   // the step's action has been issued
static uint16_t frames;        // in the current step (dwell, line progress)
static uint16_t line_frames;   // length of the current line
static kin_pose segment_start, segment_end;  // solved ends of the line's current segment
static uint16_t segment_start_frame, segment_end_frame;

static const char step_open[] FLASH_ATTR = "open";
static const char step_hover[] FLASH_ATTR = "hover";
static const char step_descend[] FLASH_ATTR = "descend";
static const char step_close[] FLASH_ATTR = "close";
static const char step_lift[] FLASH_ATTR = "lift";
static const char step_carry[] FLASH_ATTR = "carry";
static const char step_lower[] FLASH_ATTR = "lower";
static const char step_release[] FLASH_ATTR = "release";
static const char step_raise[] FLASH_ATTR = "raise";
static const char step_home[] FLASH_ATTR = "home";
static const char step_done[] FLASH_ATTR = "done";
static const char *const step_names[] FLASH_ATTR = {
    NULL,       step_open,  step_hover,   step_descend, step_close, step_lift,
    step_carry, step_lower, step_release, step_raise,   step_home,  step_done};

const char *pick_step_name(pick_step which) {
  if (which == PICK_NONE || which > PICK_DONE) return FLASH_STR("none");
  return flash_pointer(&step_names[which]);
}

static kin_status solve(const kin_geometry *geometry, float x, float y, float z,
                        const kin_pose *warm, kin_pose *pose) {
  kin_target target;
  target.x = x;
  target.y = y;
  target.z = z;
  // The settings' pitch is a preference: where straight down is out of the joints'
  // reach (the hover points, often) the solver tilts the gripper instead of refusing.
  target.pitch = geometry->default_pitch;
  target.has_pitch = 0;
  kin_result result;
  kin_status status = pick_solve(geometry, &target, warm, &result);
  if (status == KIN_OK) *pose = result.pose;
  return status;
}

kin_status pick_solve(const kin_geometry *geometry, const kin_target *target,
                      const kin_pose *warm, kin_result *result) {
  CYCLE_MARK_BEGIN(CYCLE_MARK_IK);
  kin_status status = PICK_KIN_SOLVE(geometry, target, warm, result);
  CYCLE_MARK_END(CYCLE_MARK_IK);
  if (status != KIN_OK) return status;
  bool finite = isfinite(result->pose.base) && isfinite(result->pitch);
  for (uint8_t j = 0; j < KIN_JOINTS; j++) finite = finite && isfinite(result->pose.joint[j]);
  return finite ? KIN_OK : KIN_NOT_CONVERGED;
}

// Out of line, like blend(): copied into every caller by LTO otherwise.
__attribute__((noinline)) static void current_pose(kin_pose *pose) {
  float axes[MOTION_AXES];
  motion_position(axes);
  pose->base = axes[0];
  for (uint8_t j = 0; j < KIN_JOINTS; j++) pose->joint[j] = axes[1 + j];
}

// The Cartesian point of a pose the pick needs (see pick_pose).
static void point_of(uint8_t which, float point[3]) {
  bool at_plate = which == POSE_PLATE || which == POSE_PLATE_HOVER;
  point[0] = at_plate ? settings_get(SETTING_PLATE_X) : object_x;
  point[1] = at_plate ? settings_get(SETTING_PLATE_Y) : object_y;
  point[2] = which == POSE_OBJECT  ? object_z
             : which == POSE_PLATE ? settings_get(SETTING_PLATE_Z)
                                   : settings_get(SETTING_HOVER_Z);
}

// Solve order: each pose warm-starts from the one before (the first from the arm).
static const uint8_t solve_order[POSE_COUNT] FLASH_ATTR = {POSE_OBJECT, POSE_HOVER, POSE_PLATE_HOVER,
                                                           POSE_PLATE};

kin_status pick_start(const kin_geometry *geometry, float x, float y, float grasp_z) {
  // Solved straight into place (no pick runs, see pick.h): no second set on the stack.
  step = PICK_NONE;
  object_x = x;
  object_y = y;
  object_z = grasp_z;
  // The arm's pose warm-starts the first solve from the hover slot, solved only later.
  current_pose(&poses[POSE_HOVER]);
  const kin_pose *last = &poses[POSE_HOVER];
  for (uint8_t i = 0; i < POSE_COUNT; i++) {
    uint8_t which;
    flash_copy(&which, &solve_order[i], 1);
    float point[3];
    point_of(which, point);
    kin_status status = solve(geometry, point[0], point[1], point[2], last, &poses[which]);
    if (status != KIN_OK) return status;
    last = &poses[which];
  }
  step = PICK_OPEN;
  step_started = 0;
  frames = 0;
  return KIN_OK;
}

void pick_abort(void) { step = PICK_NONE; }
bool pick_active(void) { return step != PICK_NONE; }
pick_step pick_current(void) { return (pick_step)step; }

// What each step does, indexed by step - PICK_OPEN.
typedef enum : uint8_t { ACTION_GRIP = 0, ACTION_MOVE, ACTION_LINE, ACTION_HOME } step_action;
typedef struct {
  uint8_t action;
  uint8_t from, to;  // poses (lines: from -> to; moves: to)
  uint8_t closed;    // gripper closed during the step
} step_plan;

static const step_plan step_plans[PICK_HOME - PICK_OPEN + 1] FLASH_ATTR = {
    {ACTION_GRIP, 0, 0, 0},                          // open
    {ACTION_MOVE, 0, POSE_HOVER, 0},                 // hover
    {ACTION_LINE, POSE_HOVER, POSE_OBJECT, 0},       // descend
    {ACTION_GRIP, 0, 0, 1},                          // close
    {ACTION_LINE, POSE_OBJECT, POSE_HOVER, 1},       // lift
    {ACTION_MOVE, 0, POSE_PLATE_HOVER, 1},           // carry
    {ACTION_LINE, POSE_PLATE_HOVER, POSE_PLATE, 1},  // lower
    {ACTION_GRIP, 0, 0, 0},                          // release
    {ACTION_LINE, POSE_PLATE, POSE_PLATE_HOVER, 0},  // raise
    {ACTION_HOME, 0, 0, 0},                          // home
};

static void current_plan(step_plan *plan) {
  flash_copy(plan, &step_plans[step - PICK_OPEN], sizeof(*plan));
}

static void move_axes(float axes[MOTION_AXES]) {
  motion_move_to(axes, settings_get(SETTING_SPEED), settings_get(SETTING_ACCEL));
}

// Frames for a Cartesian line between two solved poses: the rest-to-rest peaks
// (1.875 D/T, 5.77 D/T^2) of the joint distances, with room for the path's curvature.
static uint16_t line_length_frames(const kin_pose *from, const kin_pose *to) {
  float distance = fabsf(to->base - from->base);
  for (uint8_t j = 0; j < KIN_JOINTS; j++) {
    distance = fmaxf(distance, fabsf(to->joint[j] - from->joint[j]));
  }
  float duration = fmaxf(PICK_LINE_MIN_S, 2.5f * distance / settings_get(SETTING_SPEED));
  duration = fmaxf(duration, sqrtf(8.0f * distance / settings_get(SETTING_ACCEL)));
  return (uint16_t)ceilf(duration / MOTION_FRAME_S);
}

// Out of line: LTO copied it into each of its callers (-0.17 KB).
__attribute__((noinline)) static void blend(const kin_pose *from, const kin_pose *to, float s,
                                            kin_pose *pose) {
  pose->base = from->base + (to->base - from->base) * s;
  for (uint8_t j = 0; j < KIN_JOINTS; j++) {
    pose->joint[j] = from->joint[j] + (to->joint[j] - from->joint[j]) * s;
  }
}

// One frame along the line; true on the frame it ends. The IK runs once per segment
// of PICK_IK_FRAMES frames, one segment ahead, and the frames in between blend the
// segment's ends: an AVR solve takes about a frame, so a solve every frame would
// stretch every frame of the line.
static bool follow_line(const kin_geometry *geometry, const step_plan *plan, float grip) {
  frames++;
  if (frames > segment_end_frame) {
    segment_start = segment_end;
    segment_start_frame = segment_end_frame;
    segment_end_frame = segment_end_frame + PICK_IK_FRAMES;
    if (segment_end_frame > line_frames) segment_end_frame = line_frames;
    const kin_pose *from = &poses[plan->from], *to = &poses[plan->to];
    if (segment_end_frame == line_frames) {
      segment_end = *to;
    } else {
      float u = (float)segment_end_frame / (float)line_frames;
      float s = u * u * u * (10.0f + u * (-15.0f + 6.0f * u));
      float point[3];
      point_of(plan->to, point);
      float z_to = point[2];
      point_of(plan->from, point);  // the line is vertical: same x, y at both ends
      if (solve(geometry, point[0], point[1], point[2] + (z_to - point[2]) * s,
                &segment_start, &segment_end) != KIN_OK) {
        // Both ends are valid; a rare failure in between falls back to the joint-space blend.
        blend(from, to, s, &segment_end);
      }
    }
  }
  union {  // a kin_pose is the first four axes: one buffer less on the stack under the IK
    kin_pose pose;
    float axes[MOTION_AXES];
  } frame;
  blend(&segment_start, &segment_end,
        (float)(frames - segment_start_frame) / (float)(segment_end_frame - segment_start_frame),
        &frame.pose);
  frame.axes[4] = settings_get(SETTING_ROLL);
  frame.axes[5] = grip;
  motion_follow(frame.axes);
  return frames >= line_frames;
}

static float grip_of(const step_plan *plan) {
  return plan->closed ? settings_get(SETTING_GRIP_CLOSED) : settings_get(SETTING_GRIP_OPEN);
}

static void begin_step(void) {
  step_plan plan;
  current_plan(&plan);
  if (plan.action == ACTION_LINE) {
    line_frames = line_length_frames(&poses[plan.from], &poses[plan.to]);
    segment_end = poses[plan.from];
    segment_end_frame = 0;
    return;
  }
  // The arm axes: where it was heading (grip), a solved pose, or the home pose.
  float axes[MOTION_AXES];
  if (plan.action == ACTION_GRIP) {
    motion_target(axes);
  } else if (plan.action == ACTION_MOVE) {
    memcpy(axes, &poses[plan.to], sizeof(kin_pose));  // base, then the joints
  } else {
    for (uint8_t j = 0; j < 4; j++) axes[j] = settings_get(settings_home_key(j));
  }
  axes[4] = settings_get(SETTING_ROLL);
  axes[5] = grip_of(&plan);
  move_axes(axes);
}

// One frame of the running step; true when it is finished.
static bool run_step(const kin_geometry *geometry) {
  step_plan plan;
  current_plan(&plan);
  if (plan.action == ACTION_LINE) return follow_line(geometry, &plan, grip_of(&plan));
  if (motion_busy()) return false;
  return plan.action != ACTION_GRIP || ++frames >= PICK_GRIP_DWELL_MS / MOTION_FRAME_MS;
}

static pick_step enter(const kin_geometry *geometry, uint8_t next) {
  step = next;
  step_started = 1;
  frames = 0;
  if (step == PICK_DONE) {
    step = PICK_NONE;
    return PICK_DONE;
  }
  begin_step();
  // A line moves on its first frame already; the other steps are planned by this tick.
  step_plan plan;
  current_plan(&plan);
  if (plan.action == ACTION_LINE) run_step(geometry);
  return (pick_step)step;
}

pick_step pick_tick(const kin_geometry *geometry) {
  if (step == PICK_NONE) return PICK_NONE;
  if (!step_started) return enter(geometry, step);
  // The next step begins in the same frame, so the arm never idles between steps.
  if (run_step(geometry)) return enter(geometry, step + 1);
  return PICK_NONE;
}
