#include "controller.h"

#include <math.h>
#include <stddef.h>
#include <string.h>

#include "cyclemark.h"
#include "flashstr.h"
#include "kinematics.h"
#include "line.h"
#include "motion.h"
#include "pick.h"
#include "protocol.h"

static controller_io io;
static proto_framer framer;
// Everything else, cleared at once by controller_init().
static struct {
  // Per servo: the counts last written to the board (0: none since the board's power-on)
  // and the step of that write (counts per frame), which the motion invariant bounds.
  uint16_t written[SETTINGS_SERVOS];
  int8_t step[SETTINGS_SERVOS];
  uint8_t rewrite;  // the next frame writes every channel, changed or not
  uint8_t pwm_address;  // pca_addr as loaded at boot: a set of it waits for save and reset
  uint8_t pwm_fault;
  uint8_t fault_frames;
  uint8_t move_pending;  // a move, home, jog, joint or pulse awaits its arrived event
  uint8_t raw;           // a pulse command placed a servo: status says "raw"
  // Id of the pick or the move in progress (a pick takes a move over, and no move starts
  // during a pick): NO_ID when its request had none (ids are never negative).
  int32_t request_id;
  // The arm's geometry as the settings give it: built at boot and by every set and
  // defaults, the only commands that change settings, so that no frame rebuilds it.
  kin_geometry geometry;
} state;

// Words more than one reply or event writes.
static const char key_why[] FLASH_ATTR = "why";
static const char word_stopped[] FLASH_ATTR = "stopped";

#define NO_ID (-1)
OUT_OF_LINE static int32_t id_of(const proto_request *request) { return request->has_id ? request->id : NO_ID; }

// What a command handler returns, packed in 16 bits (it travels in two registers): the
// status, for an error its reason (a word of why_words, 0: none) and the key it is about
// (0: none; a protocol key + 1; SETTING_KEY + i: the request's setting i).
typedef uint16_t command_result;
#define RESULT(status, why, key) ((command_result)((status) | (why) << 4 | (key) << 9))
#define RESULT_STATUS(result) ((proto_status)((result) & 0x0F))
#define RESULT_WHY(result) (((result) >> 4) & 0x1F)
#define RESULT_KEY(result) ((result) >> 9)
#define SETTING_KEY 32
#define OK_RESULT RESULT(PROTO_OK, 0, 0)

// The reasons, in flash; kin_status_name()'s words first, in kin_status order from
// KIN_TOO_FAR (not_converged stands for anything after it).
#define WHY_WORDS(ROW)                                                                                 \
  ROW(NONE, "") ROW(TOO_FAR, "too_far") ROW(TOO_CLOSE, "too_close") ROW(BELOW_TABLE, "below_table")   \
  ROW(BASE_RANGE, "base_range") ROW(JOINT_LIMITS, "joint_limits") ROW(NOT_CONVERGED, "not_converged") \
  ROW(PATH, "path") ROW(PULSE_RANGE, "pulse_range") ROW(OUTSIDE_RANGE, "pulse_outside_range")         \
  ROW(INCONSISTENT, "inconsistent") ROW(IK, "ik")
#define WHY_ENUM(id, word) WHY_##id,
enum : uint8_t { WHY_WORDS(WHY_ENUM) WHY_COUNT };
#undef WHY_ENUM
#define WHY_WORD(id, word) word "\0"
static const char why_words[] FLASH_ATTR = WHY_WORDS(WHY_WORD);
#undef WHY_WORD
static_assert(PROTO_STATUS_COUNT <= 16 && WHY_COUNT <= 32 && PROTO_KEY_COUNT < SETTING_KEY &&
                  PROTO_MAX_SETTINGS <= 128 - SETTING_KEY,
              "a command_result holds status, reason and key");

// ---- settings views ----

// Each field of the geometry and the setting it is read from, one row per field: the
// geometry is built in one loop over them.
typedef struct {
  uint8_t offset;  // of the field in kin_geometry
  uint8_t key;     // its setting_key
} geometry_field;
#define GEOMETRY_FIELD(field, key) {(uint8_t)offsetof(kin_geometry, field), (uint8_t)(key)}
static const geometry_field geometry_fields[] FLASH_ATTR = {
    GEOMETRY_FIELD(L1, SETTING_L1),
    GEOMETRY_FIELD(L2, SETTING_L2),
    GEOMETRY_FIELD(L3, SETTING_L3),
    GEOMETRY_FIELD(base_h, SETTING_BASE_H),
    GEOMETRY_FIELD(arm_x, SETTING_ARM_X),
    GEOMETRY_FIELD(arm_y, SETTING_ARM_Y),
    GEOMETRY_FIELD(arm_yaw, SETTING_ARM_YAW),
    GEOMETRY_FIELD(base_min, SETTING_BASE_LO),
    GEOMETRY_FIELD(base_max, SETTING_BASE_HI),
    GEOMETRY_FIELD(joint_min[0], SETTING_SHOULDER_LO),
    GEOMETRY_FIELD(joint_max[0], SETTING_SHOULDER_HI),
    GEOMETRY_FIELD(joint_min[1], SETTING_ELBOW_LO),
    GEOMETRY_FIELD(joint_max[1], SETTING_ELBOW_HI),
    GEOMETRY_FIELD(joint_min[2], SETTING_WRIST_LO),
    GEOMETRY_FIELD(joint_max[2], SETTING_WRIST_HI),
    GEOMETRY_FIELD(default_pitch, SETTING_PITCH),
};
#undef GEOMETRY_FIELD
#define GEOMETRY_FIELDS (sizeof(geometry_fields) / sizeof(geometry_fields[0]))
static_assert(GEOMETRY_FIELDS * sizeof(float) == sizeof(kin_geometry), "every field of kin_geometry has its row");

static void build_geometry(kin_geometry *geometry) {
  for (const geometry_field *row = geometry_fields; row < geometry_fields + GEOMETRY_FIELDS; row++) {
    float value = settings_get((setting_key)flash_byte(&row->key));
    memcpy((char *)geometry + flash_byte(&row->offset), &value, sizeof(value));
  }
}

// A servo's calibration: its zero, us_deg, min and max settings are consecutive values,
// laid out as motion_servo is.
static_assert(SERVO_US_DEG == SERVO_ZERO + 1 && SERVO_MIN == SERVO_ZERO + 2 && SERVO_MAX == SERVO_ZERO + 3 &&
                  sizeof(motion_servo) == 4 * sizeof(int16_t),
              "motion_servo: a servo's zero, us_deg, min and max settings in order");
OUT_OF_LINE static void servo_calibration(uint8_t servo, motion_servo *calibration) {
  memcpy(calibration, settings_raw(settings_servo_key(servo, SERVO_ZERO)), sizeof(*calibration));
}

static uint8_t servo_channel(uint8_t servo) { return (uint8_t)*settings_raw(settings_servo_key(servo, SERVO_CH)); }

// How far an axis's target is from the angle of a setting (deg).
OUT_OF_LINE static float target_distance(uint8_t axis, setting_key key) {
  return fabsf(motion_targets()[axis] - settings_get(key));
}

// Whether an axis heads for the angle of a setting.
static bool heads_for(uint8_t axis, setting_key key) { return target_distance(axis, key) == 0.0f; }

// Open when the gripper's target is nearer the open angle than the closed one (closed on
// a tie). Right both while it heads for either angle and after a stop halted it midway,
// where the target is simply where it stopped.
static bool grip_is_open(void) {
  return target_distance(MOTION_GRIP, SETTING_GRIP_OPEN) < target_distance(MOTION_GRIP, SETTING_GRIP_CLOSED);
}

// ---- PWM output ----

static int16_t clamp(int16_t value, int16_t low, int16_t high) { return value < low ? low : value > high ? high : value; }

// A servo's pulse for the current pose (µs), always inside its calibrated range, and the
// board's counts for it, whose pulse is inside the range too.
OUT_OF_LINE static uint16_t pulse_of(uint8_t servo, uint16_t *counts) {
  motion_servo calibration;
  servo_calibration(servo, &calibration);
  uint16_t pulse = motion_pulse_us(&calibration, motion_positions()[servo]);
  *counts = pca_counts_within(pulse, (uint16_t)calibration.min, (uint16_t)calibration.max, PCA_PRESCALE_50HZ);
  return pulse;
}

// The pulses of the current pose; true while the output still ramps a servo towards its
// pose (after a calibration change): a board channel whose counts are not yet the pose's.
static bool pose_pulses(uint16_t pulses[SETTINGS_SERVOS]) {
  bool ramping = false;
  for (uint8_t servo = 0; servo < SETTINGS_SERVOS; servo++) {
    uint16_t counts;
    pulses[servo] = pulse_of(servo, &counts);
    if (state.written[servo] != 0 && counts != state.written[servo]) ramping = true;
  }
  return ramping && !state.pwm_fault;
}

// The motion invariant, in board counts per frame for one servo: the speed and
// acceleration settings through the servo's µs per degree, each with the rounding of a
// whole count (controller.h).
void controller_step_limits(uint8_t servo, int16_t *max_step, int16_t *max_change) {
  float counts_per_deg = fabsf(motion_us_per_deg(*settings_raw(settings_servo_key(servo, SERVO_US_DEG)))) *
                         (25.0f / (PCA_PRESCALE_50HZ + 1));
  *max_step = (int16_t)(settings_get(SETTING_SPEED) * MOTION_FRAME_S * counts_per_deg + 0.5f);
  *max_change = (int16_t)(settings_get(SETTING_ACCEL) * (MOTION_FRAME_S * MOTION_FRAME_S) * counts_per_deg + 1.5f);
  if (*max_step < 1) *max_step = 1;
}

// The step towards `wanted` this frame's write may take: within the speed limit, and
// faster than the last write's step by at most the acceleration limit (slowing down is
// not held back: a stop halts within the frame). A jump in the wanted pulse, from any
// cause, becomes a ramp.
static int16_t limit_step(uint8_t servo, uint16_t wanted) {
  int16_t step = (int16_t)(wanted - state.written[servo]);
  int16_t last = state.step[servo], max_step, max_change;
  controller_step_limits(servo, &max_step, &max_change);
  // Speeding up from a standstill or against the last step starts from 0.
  if ((last > 0) != (step > 0)) last = 0;
  int16_t most = (last < 0 ? -last : last) + max_change;
  if (most > max_step) most = max_step;
  return clamp(step, -most, most);
}

// The servo's counts to the board, within the motion invariant (except for the first
// write after the board's power-on, which has nothing to follow).
static uint8_t write_servo(uint8_t servo, uint16_t wanted) {
  uint16_t counts = wanted;
  int16_t step = 0;
  if (state.written[servo] != 0) {
    step = limit_step(servo, wanted);
    counts = (uint16_t)(state.written[servo] + step);
  }
  if (counts == state.written[servo] && !state.rewrite) {
    state.step[servo] = 0;
    return 0;
  }
  uint8_t error = pca_write_counts(&io.bus, state.pwm_address, servo_channel(servo), counts);
  if (error == 0) {
    state.written[servo] = counts;
    state.step[servo] = (int8_t)step;
  }
  return error;
}

static void report_id(int32_t id);

// The pick's event of a step it entered, with the pick's id; an aborted pick's says why.
OUT_OF_LINE static void report_pick_step(pick_step step, const char *flash_why) {
  report_event_begin(FLASH_STR("pick"));
  report_key(FLASH_STR("step"));
  report_string(pick_step_name(step));
  report_id(state.request_id);
  if (step == PICK_ABORTED) {
    report_key(key_why);
    report_string(flash_why);
  }
  report_end();
}

// The request in progress ends: a pick with an aborted pick event, a move with stopped;
// both name the request and why.
static void end_request(const char *flash_why) {
  if (pick_active()) {
    report_pick_step(PICK_ABORTED, flash_why);
  } else if (state.move_pending) {
    report_event_begin(word_stopped);
    report_id(state.request_id);
    report_key(key_why);
    report_string(flash_why);
    report_end();
  }
}

// The angle of a servo whose pulse is `pulse` (µs, through its calibration).
OUT_OF_LINE static float angle_of_pulse(uint8_t servo, float pulse) {
  motion_servo calibration;
  servo_calibration(servo, &calibration);
  return (pulse - calibration.zero) / motion_us_per_deg(calibration.us_deg);
}

// A move or line under way (a line from its start, before its first frame).
static bool arm_moving(void) { return motion_busy() || line_active(); }

// The arm halts where it is: no pick, no line, no plan, no arrival due (stop, a fault, an
// IK failure).
OUT_OF_LINE static void halt(void) {
  pick_abort();
  line_stop();
  motion_stop();
  state.move_pending = 0;
}

static void enter_fault(void) {
  end_request(proto_status_name(PROTO_PWM_FAULT));
  state.pwm_fault = 1;
  halt();
  memset(state.step, 0, sizeof(state.step));  // the board, if it still runs, holds its pulses
  state.fault_frames = 0;
  report_text(FLASH_STR("{\"event\":\"fault\",\"error\":\"pwm_i2c\""));
  report_end();
}

// The next frame writes every channel, changed or not.
OUT_OF_LINE static void rewrite_all_channels(void) { state.rewrite = 1; }

// At the boot's address also when retried: an unsaved pca_addr must not redirect them.
static bool start_pwm(void) {
  rewrite_all_channels();
  return pca_init(&io.bus, state.pwm_address, PCA_PRESCALE_50HZ) == 0;
}

// The pulses of the current pose to the board, the channels whose counts changed, each
// within the motion invariant; a failed write puts the arm in fault; while in fault, the
// board is tried again now and then. Each pulse goes straight to its counts: no buffer of
// pulses on the stack.
static void output_frame(void) {
  if (state.pwm_fault) {
    if (++state.fault_frames < CONTROLLER_FAULT_RETRY_FRAMES) return;
    state.fault_frames = 0;
    if (start_pwm()) state.pwm_fault = 0;
    return;  // written from the next frame on
  }
  for (uint8_t servo = 0; servo < SETTINGS_SERVOS; servo++) {
    uint16_t counts;
    pulse_of(servo, &counts);
    if (write_servo(servo, counts) != 0) {
      enter_fault();
      return;
    }
  }
  state.rewrite = 0;
}

static void start_motion(const float axes[MOTION_AXES], float speed) {
  motion_move_to(axes, speed, settings_get(SETTING_ACCEL));
  // The eased start changes the first frame's pulse by less than one count; the frame
  // after a motion command still writes the registers, so the start is seen at once.
  rewrite_all_channels();
}

// Heads for where the arm was heading, the roll at its setting and the gripper at `grip`.
OUT_OF_LINE static void retarget(float grip) {
  float axes[MOTION_AXES];
  motion_target(axes);
  axes[MOTION_ROLL] = settings_get(SETTING_ROLL);
  axes[MOTION_GRIP] = grip;
  start_motion(axes, settings_get(SETTING_SPEED));
}

// ---- replies ----

static void report_angles(const float axes[]) {
  report_key(FLASH_STR("angles"));
  report_fixed_array(axes, 4, 1);
}

OUT_OF_LINE void report_id(int32_t id) {
  if (id < 0) return;  // NO_ID
  report_key(FLASH_STR("id"));
  report_integer(id);
}

OUT_OF_LINE static void reply_begin(const proto_request *request) {
  report_reply_begin(true, request->has_id, request->id);
}

// {"ok":true[,"id":N]}
OUT_OF_LINE static void reply_ok(const proto_request *request) {
  reply_begin(request);
  report_end();
}

// {"ok":true[,"id":N],"angles":[...]  (the caller ends the line)
static void reply_angles(const proto_request *request, const float axes[]) {
  reply_begin(request);
  report_angles(axes);
}

OUT_OF_LINE static command_result unreachable(kin_status status) {
  if (status == KIN_BAD_INPUT) return RESULT(PROTO_BAD_VALUE, 0, 0);
  if (status > KIN_NOT_CONVERGED) status = KIN_NOT_CONVERGED;
  return RESULT(PROTO_UNREACHABLE, WHY_TOO_FAR + (status - KIN_TOO_FAR), 0);
}

// ---- commands: each returns its result, and on success has written its reply ----
// The two that solve the IK are kept out of line: inlined into one frame, their locals
// would add up with the others' on the stack under the IK solve (the deepest path of
// the firmware).
#define COMMAND OUT_OF_LINE static command_result

// A move under way (move, home, joint, pulse): its arrived event, with the
// request's id, is due.
static command_result awaiting_arrival(const proto_request *request) {
  state.move_pending = 1;
  state.request_id = id_of(request);
  return OK_RESULT;
}

// The tip of a pose: world x, y, z and the gripper's pitch.
static void tip_of(const float axes[MOTION_AXES], kin_tip *tip) {
  kin_pose pose;
  line_pose_of(axes, &pose);
  kin_tip_of(&state.geometry, &pose, tip);
}

// The request's speed, at most the setting.
static float request_speed(const proto_request *request) {
  float speed = settings_get(SETTING_SPEED);
  if (proto_has(request, PROTO_KEY_SPEED) && request->speed < speed) speed = request->speed;
  return speed;
}

// Heads for `axes` at the request's speed (at most the setting) after a plain ok: the
// reply is not kept waiting for the plan, and it is short (its bytes at 115200 baud are
// most of a move line's answer time); the angles come with the arrived event.
OUT_OF_LINE static command_result move_to(const proto_request *request, const float axes[MOTION_AXES], bool raw) {
  float speed = request_speed(request);
  state.raw = raw;
  reply_ok(request);
  start_motion(axes, speed);
  return awaiting_arrival(request);
}

OUT_OF_LINE static float grasp_z(const proto_request *request) {
  return proto_has(request, PROTO_KEY_Z) ? request->z : settings_get(SETTING_GRASP_Z);
}

// Heads for `target`, solved from the arm's pose: a point move, or (`line`) a straight line
// of the tip from where it is (at rest), checked whole before it starts. A plain ok, then
// the arrived event.
OUT_OF_LINE static command_result move_tip(const proto_request *request, const kin_target *target, bool line) {
  if (line && arm_moving()) return RESULT(PROTO_BUSY, 0, 0);
  const kin_geometry *geometry = &state.geometry;
  kin_pose from;
  line_pose_of(motion_positions(), &from);
  kin_pose end;
  kin_status status = pick_solve(geometry, target, &from, &end);
  if (status != KIN_OK) return unreachable(status);
  if (!line) {
    float axes[MOTION_AXES];
    motion_target(axes);  // the gripper and roll keep their targets
    line_axes_of(&end, axes);
    return move_to(request, axes, false);
  }
  // The end pitch is the point move's: the requested one, or the solver's choice.
  kin_tip goal;
  kin_tip_of(geometry, &end, &goal);
  memcpy(&goal.x, &target->x, 3 * sizeof(float));  // x, y, z
  if (!line_clear(geometry, &from, &goal)) return RESULT(PROTO_UNREACHABLE, WHY_PATH, 0);
  state.raw = 0;
  reply_ok(request);
  line_start(geometry, &from, &goal, &end, request_speed(request), settings_get(SETTING_ACCEL));
  rewrite_all_channels();
  return awaiting_arrival(request);
}

// A move's x, y, z, pitch, or a jog's dx, dy, dz, dpitch (in the same fields), as an array.
static const float *request_point(const proto_request *request) { return &request->x; }
static_assert(offsetof(proto_request, y) == offsetof(proto_request, x) + sizeof(float) &&
                  offsetof(proto_request, z) == offsetof(proto_request, x) + 2 * sizeof(float) &&
                  offsetof(proto_request, pitch) == offsetof(proto_request, x) + 3 * sizeof(float),
              "proto_request: x, y, z, pitch as a tip's");

COMMAND command_move(const proto_request *request, const char *) {
  kin_target target;
  memcpy(&target.x, request_point(request), 4 * sizeof(float));  // x, y, z, pitch
  target.z = grasp_z(request);
  target.has_pitch = proto_has(request, PROTO_KEY_PITCH);
  return move_tip(request, &target, request->line);
}

// A relative move of the tip along a straight line: any of dx, dy, dz (world mm) and
// dpitch (deg), at least one.
COMMAND command_jog(const proto_request *request, const char *) {
  if (!(request->has & (PROTO_BIT(DX) | PROTO_BIT(DY) | PROTO_BIT(DZ) | PROTO_BIT(DPITCH)))) {
    return RESULT(PROTO_MISSING_VALUE, 0, PROTO_KEY_DX + 1);
  }
  kin_tip tip;
  tip_of(motion_positions(), &tip);
  // x, y, z and pitch each plus its step (dx, dy, dz, dpitch); the solver takes any turn
  // of the pitch.
  kin_target target;
  for (uint8_t k = 0; k < 4; k++) (&target.x)[k] = (&tip.x)[k] + request_point(request)[k];
  target.has_pitch = 1;
  command_result result = move_tip(request, &target, true);
  // Without dpitch the pitch is held where it can be; where it cannot reach the end, the
  // end takes the pitch a point move would.
  if (RESULT_STATUS(result) != PROTO_UNREACHABLE || proto_has(request, PROTO_KEY_DPITCH)) return result;
  target.has_pitch = 0;
  return move_tip(request, &target, true);
}

COMMAND command_pick(const proto_request *request, const char *) {
  float object[3];
  memcpy(object, request_point(request), 2 * sizeof(float));  // x, y
  object[2] = grasp_z(request);
  float place[3];
  uint8_t plate = proto_has(request, PROTO_KEY_PLATE) ? request->plate : 1;
  for (uint8_t i = 0; i < 3; i++) place[i] = settings_get(settings_plate_key(plate, i));
  if (proto_has(request, PROTO_KEY_TO)) {  // at the plate's height
    memcpy(place, request->to, sizeof(request->to));
  }
  bool path;
  kin_status status = pick_start(&state.geometry, object, place, &path);
  if (path) return RESULT(PROTO_UNREACHABLE, WHY_PATH, 0);
  if (status != KIN_OK) return unreachable(status);
  state.move_pending = 0;  // a move under way is taken over by the pick
  state.raw = 0;
  rewrite_all_channels();
  state.request_id = id_of(request);
  return OK_RESULT;
}

static command_result command_grip(const proto_request *request, const char *) {
  retarget(settings_get(request->open ? SETTING_GRIP_OPEN : SETTING_GRIP_CLOSED));
  return OK_RESULT;
}

static command_result command_home(const proto_request *request, const char *) {
  float axes[MOTION_AXES];
  motion_target(axes);
  settings_get_run(SETTING_HOME_BASE, 4, axes);
  axes[MOTION_ROLL] = settings_get(SETTING_ROLL);
  return move_to(request, axes, false);
}

// One servo to an angle, the others held where they are (a move under way stops there),
// refused when the angle's pulse, in whole µs as the output makes it, is outside the
// servo's calibrated range.
static command_result move_servo(const proto_request *request, uint8_t servo, float deg, bool raw) {
  motion_servo calibration;
  servo_calibration(servo, &calibration);
  float pulse = calibration.zero + motion_us_per_deg(calibration.us_deg) * deg;
  if (!(pulse > calibration.min - 0.5f && pulse < calibration.max + 0.5f)) {
    return RESULT(PROTO_UNREACHABLE, WHY_PULSE_RANGE, 0);
  }
  float axes[MOTION_AXES];
  motion_position(axes);
  axes[servo] = deg;
  return move_to(request, axes, raw);
}

COMMAND command_joint(const proto_request *request, const char *) {
  uint8_t joint = request->joint;
  float deg = request->deg;
  if (joint < SETTINGS_JOINTS &&
      (deg < settings_get(settings_joint_low_key(joint)) || deg > settings_get(settings_joint_high_key(joint)))) {
    return RESULT(PROTO_UNREACHABLE, WHY_JOINT_LIMITS, 0);
  }
  return move_servo(request, joint, deg, false);
}

// A raw pulse on a servo's channel: a move of that servo alone to the angle whose pulse
// it is, so it keeps the speed and acceleration limits; the joint limits do not apply
// (the pulse is how a servo is calibrated), its calibrated range does.
COMMAND command_pulse(const proto_request *request, const char *) {
  uint8_t servo = 0;
  while (servo < SETTINGS_SERVOS && servo_channel(servo) != request->ch) servo++;
  if (servo == SETTINGS_SERVOS) return RESULT(PROTO_BAD_VALUE, 0, PROTO_KEY_CH + 1);
  return move_servo(request, servo, angle_of_pulse(servo, request->us), true);
}

static command_result command_stop(const proto_request *request, const char *) {
  // Halted: the pick (its id), else a move under way (a move's or home's id), else nothing.
  bool halted = pick_active() || arm_moving();
  int32_t halted_id = pick_active() || state.move_pending ? state.request_id : NO_ID;
  halt();
  reply_angles(request, motion_positions());
  report_end();
  if (halted) {
    report_event_begin(word_stopped);
    report_id(halted_id);
    report_end();
  }
  return OK_RESULT;
}

// "moving" also while the output still ramps a servo towards its pose.
COMMAND command_status(const proto_request *request, const char *) {
  uint16_t pulses[SETTINGS_SERVOS];
  bool ramping = pose_pulses(pulses);
  reply_begin(request);
  report_key(FLASH_STR("state"));
  report_string(pick_active()             ? FLASH_STR("picking")
                : arm_moving() || ramping ? FLASH_STR("moving")
                : state.raw               ? FLASH_STR("raw")
                                          : FLASH_STR("idle"));
  report_angles(motion_positions());
  kin_tip tip;
  tip_of(motion_positions(), &tip);
  report_key(FLASH_STR("tip"));
  report_fixed_array(&tip.x, 3, 1);  // x, y, z
  report_key(FLASH_STR("pitch"));
  report_fixed(tip.pitch, 1);
  report_key(FLASH_STR("pulses"));
  report_integer_array(pulses, SETTINGS_SERVOS);
  report_key(FLASH_STR("grip"));
  report_string(grip_is_open() ? FLASH_STR("open") : FLASH_STR("closed"));
  report_end();
  return OK_RESULT;
}

// {"ok":true,"commands":["move x y z ...",...]}: each command's word and its keys.
static command_result command_help(const proto_request *request, const char *) {
  reply_begin(request);
  report_key(FLASH_STR("commands"));
  for (uint8_t command = 0; command < PROTO_COMMAND_COUNT; command++) {
    report_text(command == 0 ? FLASH_STR("[\"") : FLASH_STR(",\""));
    report_text(proto_command_name((proto_command)command));
    proto_keys keys = proto_command_keys((proto_command)command);
    for (uint8_t key = 0; keys != 0; key++, keys >>= 1) {
      if (!(keys & 1u)) continue;
      report_text(FLASH_STR(" "));
      report_text(proto_key_name((proto_key)key));
    }
    report_text(FLASH_STR("\""));
  }
  report_text(FLASH_STR("]"));
  report_end();
  return OK_RESULT;
}

static command_result command_get(const proto_request *request, const char *line) {
  uint8_t first = 0, last = SETTINGS_COUNT;
  if (proto_has(request, PROTO_KEY_KEY)) {
    first = settings_find(line + request->key.start, request->key.length);
    if (first == SETTING_NONE) return RESULT(PROTO_UNKNOWN_KEY, 0, PROTO_KEY_KEY + 1);
    last = first + 1;
  }
  reply_begin(request);
  for (uint8_t k = first; k < last; k++) {
    char name[SETTINGS_NAME_MAX];
    report_key_text(name, settings_name((setting_key)k, name));
    report_number(settings_get((setting_key)k), settings_decimals((setting_key)k));
  }
  report_end();
  return OK_RESULT;
}

// set and defaults: new settings, a set's all checked and taken at once. Then the roll
// and gripper head for their (possibly new) angles, and every channel is written again
// (a channel or calibration may have changed); the output ramps to new pulses.
// A servo's pulse range may not leave out the pulse the board makes now: the output would
// have to jump into it (the motion invariant) or stay out of it (the range) otherwise.
static bool holds_pulse(uint8_t servo, int16_t min_us, int16_t max_us) {
  uint32_t pulse_25 = (uint32_t)state.written[servo] * (PCA_PRESCALE_50HZ + 1);  // 25 x µs
  return state.written[servo] == 0 || (pulse_25 >= (uint32_t)min_us * 25u && pulse_25 <= (uint32_t)max_us * 25u);
}

COMMAND command_settings(const proto_request *request, const char *line) {
  bool was_open = grip_is_open();
  if (request->command == PROTO_CMD_DEFAULTS) {
    for (uint8_t servo = 0; servo < SETTINGS_SERVOS; servo++) {
      if (!holds_pulse(servo, SETTINGS_DEFAULT_MIN_US, SETTINGS_DEFAULT_MAX_US)) {
        return RESULT(PROTO_BAD_VALUE, WHY_OUTSIDE_RANGE, 0);
      }
    }
    settings_load_defaults();
  } else {
    settings_change changes[PROTO_MAX_SETTINGS];
    for (uint8_t i = 0; i < request->setting_count; i++) {
      const proto_setting *setting = &request->settings[i];
      setting_key key = settings_find(line + setting->name.start, setting->name.length);
      if (key == SETTING_NONE) return RESULT(PROTO_UNKNOWN_KEY, 0, SETTING_KEY + i);
      changes[i].key = key;
      changes[i].value = setting->value;
      if (!settings_valid(key, setting->value)) return RESULT(PROTO_BAD_VALUE, 0, SETTING_KEY + i);
      int16_t us = (int16_t)setting->value;  // a valid pulse is whole
      for (uint8_t servo = 0; servo < SETTINGS_SERVOS; servo++) {
        if ((key == settings_servo_key(servo, SERVO_MIN) && !holds_pulse(servo, us, 4000)) ||
            (key == settings_servo_key(servo, SERVO_MAX) && !holds_pulse(servo, 0, us))) {
          return RESULT(PROTO_BAD_VALUE, WHY_OUTSIDE_RANGE, SETTING_KEY + i);
        }
      }
    }
    // Each value is valid alone: what is left is how they fit together (min < max, ...).
    if (!settings_apply(changes, request->setting_count)) return RESULT(PROTO_BAD_VALUE, WHY_INCONSISTENT, 0);
  }
  build_geometry(&state.geometry);
  setting_key grip = was_open ? SETTING_GRIP_OPEN : SETTING_GRIP_CLOSED;
  if (!heads_for(MOTION_ROLL, SETTING_ROLL) || !heads_for(MOTION_GRIP, grip)) retarget(settings_get(grip));
  rewrite_all_channels();
  return OK_RESULT;
}

static command_result command_save(const proto_request *, const char *) {
  return RESULT(settings_save(&io.storage) ? PROTO_OK : PROTO_EEPROM, 0, 0);
}

// The controller's half of each row of the command table (protocol.h): needs, handler.
typedef command_result (*command_handler)(const proto_request *request, const char *line);
typedef struct {
  uint8_t needs;
  command_handler handler;
} command_row;
#define COMMAND_ROW(id, word, keys, required, needs, handler) {(needs), command_##handler},
static const command_row command_rows[PROTO_COMMAND_COUNT] FLASH_ATTR = {PROTO_COMMANDS(COMMAND_ROW)};
#undef COMMAND_ROW

static command_result dispatch(const proto_request *request, const char *line) {
  command_row row;
  flash_copy(&row, &command_rows[request->command], sizeof(row));
  if ((row.needs & (PROTO_NEEDS_NO_PICK | PROTO_NEEDS_IDLE)) && pick_active()) return RESULT(PROTO_BUSY, 0, 0);
  if ((row.needs & PROTO_NEEDS_PWM) && state.pwm_fault) return RESULT(PROTO_PWM_FAULT, 0, 0);
  if ((row.needs & PROTO_NEEDS_IDLE) && arm_moving()) return RESULT(PROTO_BUSY, 0, 0);
  command_result result = row.handler(request, line);
  if (result == OK_RESULT && (row.needs & PROTO_REPLIES_PLAIN)) {
    reply_ok(request);
  }
  return result;
}

// Out of line, like run_cartesian_frame(): the sketch's loop() would otherwise hold the
// request and the tick's locals in one frame, both under every IK solve.
OUT_OF_LINE NOT_SPECIALISED static void handle_line(char *line, uint8_t length) {
  CYCLE_MARK_BEGIN(CYCLE_MARK_LINE);
  proto_request request;
  proto_status status = proto_parse(line, length, &request);
  command_result result = status == PROTO_OK ? dispatch(&request, line) : RESULT(status, 0, 0);
  status = RESULT_STATUS(result);
  if (status != PROTO_OK) {
    report_error_begin(status, request.has_id, request.id);
    if (RESULT_WHY(result)) {
      report_key(key_why);
      report_string(flash_word(why_words, RESULT_WHY(result)));
    }
    // A parse error names the request's key (of the line, or one it lacks); a handler's
    // error, the key its result names.
    proto_slice key = request.error_key;
    proto_key named = request.error_missing;
    uint8_t which = RESULT_KEY(result);
    if (which >= SETTING_KEY) {
      key = request.settings[which - SETTING_KEY].name;
    } else if (which == PROTO_KEY_KEY + 1) {
      key = request.key;
    } else if (which != 0) {
      named = (proto_key)(which - 1);
    }
    if (key.length != 0 || named != PROTO_KEY_NONE) {
      report_key(FLASH_STR("key"));
      if (key.length != 0) {
        report_string_text(line + key.start, key.length);
      } else {
        report_string(proto_key_name(named));
      }
    }
    report_end();
  }
  CYCLE_MARK_END(CYCLE_MARK_LINE);
}

void controller_receive_waiting(uint8_t waiting, uint8_t capacity) { proto_framer_waiting(&framer, waiting, capacity); }

bool controller_receive(uint8_t byte) {
  proto_line_event event = proto_framer_push(&framer, byte);
  if (event == PROTO_LINE_PENDING) return false;
  if (event == PROTO_LINE_READY) {
    handle_line(framer.line, framer.length);
  } else {
    // A line that lost bytes is never parsed: its fragments could make any other reply,
    // or even a valid request. Nothing of it, the id included, can be trusted.
    proto_status status = event == PROTO_LINE_OVERFLOW ? PROTO_LINE_TOO_LONG
                          : event == PROTO_LINE_OVERRUN ? PROTO_INPUT_OVERRUN
                                                        : PROTO_BAD_JSON;
    report_error(status, false, 0, NULL);
  }
  return true;
}

// ---- frames ----

static void run_pick_frame(const kin_geometry *geometry) {
  pick_step step = pick_tick(geometry);
  if (step == PICK_NONE) return;
  report_pick_step(step, flash_word(why_words, WHY_IK));
  if (step == PICK_ABORTED) halt();
}

// One frame of a jog or line move; true on its last. A frame that cannot keep the tip on
// the line ends the request there.
static bool run_line_frame(const kin_geometry *geometry) {
  line_outcome outcome = line_tick(geometry);
  if (outcome == LINE_FAILED) {
    end_request(flash_word(why_words, WHY_IK));
    halt();
  }
  return outcome == LINE_DONE;
}

// The frame of a pick or a line; true when a line ended on its goal. Out of line, like
// handle_line(): the sketch's loop() would otherwise hold its locals and the request's in
// one frame.
OUT_OF_LINE static bool run_cartesian_frame(void) {
  if (pick_active()) {
    run_pick_frame(&state.geometry);
    return false;
  }
  return run_line_frame(&state.geometry);
}

void controller_tick(void) {
  CYCLE_MARK_BEGIN(CYCLE_MARK_MOTION);
  bool arrived = false;
  if (pick_active() || line_active()) arrived = run_cartesian_frame();
  arrived |= motion_tick();
  output_frame();
  // No move is pending during a pick: the pick takes it over, moves are refused meanwhile.
  if (arrived && state.move_pending) {
    state.move_pending = 0;
    report_event_begin(FLASH_STR("arrived"));
    report_id(state.request_id);
    report_angles(motion_positions());
    report_end();
  }
  CYCLE_MARK_END(CYCLE_MARK_MOTION);
}

// Reads one register of the board; false when it does not answer.
static bool read_register(uint8_t reg, uint8_t *value) {
  return io.bus.read(state.pwm_address, reg, value, 1) == 0;
}

// The pose the board still drives, when it is set up as the firmware leaves it (50 Hz,
// awake, outputs on: a reset of the Uno alone); false at its power-on defaults or when
// it cannot be read. Nothing is written to it here.
static bool read_board_pose(float axes[MOTION_AXES]) {
  uint8_t mode1, mode2, prescale;
  if (!read_register(PCA_REG_MODE1, &mode1) || !read_register(PCA_REG_MODE2, &mode2) ||
      !read_register(PCA_REG_PRESCALE, &prescale)) {
    return false;
  }
  if ((mode1 & (PCA_MODE1_SLEEP | PCA_MODE1_AI)) != PCA_MODE1_AI || !(mode2 & PCA_MODE2_OUTDRV) ||
      prescale != PCA_PRESCALE_50HZ) {
    return false;
  }
  for (uint8_t servo = 0; servo < SETTINGS_SERVOS; servo++) {
    uint16_t counts;
    // A channel off (no count, or the full-off bit) is not driving this servo.
    if (pca_read_counts(&io.bus, state.pwm_address, servo_channel(servo), &counts) != 0 ||
        (uint16_t)(counts - 1) >= PCA_FULL_OFF - 1) {
      return false;
    }
    axes[servo] = angle_of_pulse(servo, counts * ((PCA_PRESCALE_50HZ + 1) / 25.0f));
    state.written[servo] = counts;
  }
  return true;
}

// Out of line for the same reason as settings_load(): main() calls it once.
OUT_OF_LINE void controller_init(const controller_io *new_io) {
  io = *new_io;
  report_init(io.output);
  proto_framer_init(&framer);
  pick_abort();
  memset(&state, 0, sizeof(state));

  settings_origin origin = settings_load(&io.storage);
  build_geometry(&state.geometry);
  state.pwm_address = (uint8_t)*settings_raw(SETTING_PCA_ADDR);
  // A board still driving the servos keeps them where they are; one at its power-on
  // defaults gets the home pose once, at once: there is no way to know where they are.
  float axes[MOTION_AXES];
  bool resumed = read_board_pose(axes);
  if (!resumed) {
    memset(state.written, 0, sizeof(state.written));
    settings_get_run(SETTING_HOME_BASE, 4, axes);
    axes[MOTION_ROLL] = settings_get(SETTING_ROLL);
    axes[MOTION_GRIP] = settings_get(SETTING_GRIP_OPEN);
  }
  report_text(FLASH_STR("{\"event\":\"boot\",\"fw\":\"huepick\",\"version\":\"" CONTROLLER_FIRMWARE_VERSION
                        "\",\"settings\":"));
  // "settings":"eeprom","slot":N, or "settings":"defaults","why":"<the origin's word>"
  if (origin != SETTINGS_FROM_STORAGE) {
    report_string(FLASH_STR("defaults"));
    report_key(key_why);
  }
  report_string(flash_word(FLASH_STR("eeprom\0blank\0bad_crc\0old_version\0bad_values"), origin));
  if (origin == SETTINGS_FROM_STORAGE) {
    report_key(FLASH_STR("slot"));
    report_integer(settings_slot());
  }
  report_key(FLASH_STR("start"));
  report_string(resumed ? FLASH_STR("resumed") : FLASH_STR("home"));
  report_end();

  motion_init(axes);
  if (resumed) {
    output_frame();  // rewrites only a channel whose pulse comes out a count apart
  } else if (start_pwm()) {
    output_frame();
  } else {
    enter_fault();
  }
}

bool controller_pwm_fault(void) { return state.pwm_fault != 0; }
void controller_pulses(uint16_t pulses[SETTINGS_SERVOS]) { pose_pulses(pulses); }
