// Synchronized joint motion, one step per PWM frame.
//
// A move is one quintic per axis, all sharing one duration, so every axis arrives at
// the same frame. Each axis starts from its current position AND velocity and ends at
// rest with zero acceleration (eased start and stop):
//     q(t) = q_target - D (1 - s(u)) + v0 T h(u),   u = t / T
//     s(u) = 10u^3 - 15u^4 + 6u^5            (rest-to-rest, minimum jerk)
//     h(u) = u - 6u^3 + 8u^4 - 3u^5          (carries the start velocity v0, h(1)=h'(1)=0)
// T is the shortest multiple of the frame whose sampled velocity and acceleration stay
// within the limits, so a retarget mid-move never jumps in velocity.
//
// Angles in degrees, time in seconds. Axis order: base, shoulder, elbow, wrist, roll, grip.
#ifndef HUEPICK_MOTION_H
#define HUEPICK_MOTION_H

#include <stdint.h>

#define MOTION_AXES 6
#define MOTION_ROLL 4  // the gripper's roll about its own axis
#define MOTION_GRIP 5  // the gripper's jaws
#define MOTION_FRAME_MS 20
#define MOTION_FRAME_S 0.02f
// Intervals per plan at whose ends the limits are checked (the table in motion.cpp).
#define MOTION_CHECK_SAMPLES 16
// The check aims this far below the limits so the peaks between samples stay inside.
#define MOTION_LIMIT_MARGIN 0.97f

// A servo's calibration as the settings keep it (int16 each, in this order).
typedef struct {
  int16_t zero;      // pulse at angle 0 (µs)
  int16_t us_deg;    // hundredths of a µs per degree, signed
  int16_t min, max;  // the calibrated pulse range (µs)
} motion_servo;

// The µs per degree (signed) of a servo's us_deg, kept in hundredths.
float motion_us_per_deg(int16_t us_deg);
// The pulse for an angle, always inside [min, max] (NaN gives min).
uint16_t motion_pulse_us(const motion_servo *servo, float angle);

// At rest at `pose`.
void motion_init(const float pose[MOTION_AXES]);
// Head for `target` with these limits (deg/s, deg/s^2). Planned at once, from the
// position and velocity of the last frame; the next tick takes the first step, and a
// later call before that tick wins.
void motion_move_to(const float target[MOTION_AXES], float speed, float accel);
// Stream mode: this frame's pose is `pose` (the pick's Cartesian lines); the velocity
// follows from the step, so a later move_to continues smoothly.
void motion_follow(const float pose[MOTION_AXES]);
// Halt at the current pose at once, dropping any plan.
void motion_stop(void);
// Advances one frame. True on the frame a planned move reaches its target.
bool motion_tick(void);

// The larger of the two (`than` when `value` is NaN): fmaxf without libm's.
float motion_larger(float value, float than);
// Shortest rest-to-rest move over `distance` (deg) within the limits (s).
float motion_rest_duration(float distance, float speed, float accel);
// s(u) above: 0 at u = 0, 1 at u = 1, flat at both ends.
float motion_ease(float u);

bool motion_busy(void);  // planned or streaming
// The current pose and the target, in place (MOTION_AXES floats each; a kin_pose is
// the first four), valid until the next motion call.
const float *motion_positions(void);
const float *motion_targets(void);
void motion_position(float pose[MOTION_AXES]);  // copies
void motion_velocity(float velocity[MOTION_AXES]);  // of the last frame's step (deg/s)
void motion_target(float target[MOTION_AXES]);  // copies: where the current move ends
float motion_duration(void);  // of the current plan (s)

#endif
