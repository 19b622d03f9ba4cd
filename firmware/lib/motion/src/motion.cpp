#include "motion.h"

#include <math.h>
#include <string.h>

typedef enum { MODE_IDLE = 0, MODE_PLANNED, MODE_FOLLOW } motion_mode;

static float target[MOTION_AXES];
static float delta[MOTION_AXES];           // target - position at the plan's start
static float start_velocity[MOTION_AXES];  // deg/s at the plan's start
static float position[MOTION_AXES];
static float velocity[MOTION_AXES];
static float plan_time, plan_duration;
static float speed_limit, accel_limit;
static uint8_t mode;
static uint8_t replan;
static uint8_t followed;

uint16_t motion_pulse_us(const motion_servo *servo, float angle) {
  float pulse = servo->zero + servo->us_deg * angle;
  if (!(pulse >= servo->min)) pulse = servo->min;
  if (pulse > servo->max) pulse = servo->max;
  return (uint16_t)(pulse + 0.5f);
}

void motion_init(const float pose[MOTION_AXES]) {
  memcpy(position, pose, sizeof(position));
  memcpy(target, pose, sizeof(target));
  memset(delta, 0, sizeof(delta));
  memset(start_velocity, 0, sizeof(start_velocity));
  memset(velocity, 0, sizeof(velocity));
  plan_time = plan_duration = 0.0f;
  speed_limit = accel_limit = 1.0f;
  mode = MODE_IDLE;
  replan = 0;
  followed = 0;
}

void motion_move_to(const float new_target[MOTION_AXES], float speed, float accel) {
  memcpy(target, new_target, sizeof(target));
  speed_limit = speed;
  accel_limit = accel;
  replan = 1;
}

void motion_follow(const float pose[MOTION_AXES]) {
  for (uint8_t axis = 0; axis < MOTION_AXES; axis++) {
    velocity[axis] = (pose[axis] - position[axis]) / MOTION_FRAME_S;
    position[axis] = pose[axis];
  }
  memcpy(target, pose, sizeof(target));
  mode = MODE_FOLLOW;
  replan = 0;
  followed = 1;
}

void motion_stop(void) {
  memcpy(target, position, sizeof(target));
  memset(velocity, 0, sizeof(velocity));
  mode = MODE_IDLE;
  replan = 0;
}

// Derivatives by u of the two basis polynomials (see motion.h).
static void basis_slopes(float u, float *s1, float *s2, float *h1, float *h2) {
  float w = 1.0f - u;
  *s1 = 30.0f * u * u * w * w;
  *s2 = 60.0f * u * w * (1.0f - 2.0f * u);
  *h1 = 1.0f + u * u * (-18.0f + u * (32.0f - 15.0f * u));
  *h2 = u * (-36.0f + u * (96.0f - 60.0f * u));
}

static bool within_limits(float duration) {
  float inverse = 1.0f / duration;
  for (uint8_t k = 0; k <= MOTION_CHECK_SAMPLES; k++) {
    float s1, s2, h1, h2;
    basis_slopes((float)k / MOTION_CHECK_SAMPLES, &s1, &s2, &h1, &h2);
    for (uint8_t axis = 0; axis < MOTION_AXES; axis++) {
      float d = delta[axis], v0 = start_velocity[axis];
      if (d == 0.0f && v0 == 0.0f) continue;
      // A start faster than a new, lower limit can only be slowed down, not undone.
      float speed = fmaxf(MOTION_LIMIT_MARGIN * speed_limit, fabsf(v0) * 1.0001f);
      float v = d * s1 * inverse + v0 * h1;
      float a = (d * s2 * inverse + v0 * h2) * inverse;
      if (fabsf(v) > speed || fabsf(a) > MOTION_LIMIT_MARGIN * accel_limit) return false;
    }
  }
  // Near u = 0, v = v0 + u^2 (30 D/T - 18 v0): a start at or over the limit must not
  // speed up at first, where the samples are too sparse to see it.
  for (uint8_t axis = 0; axis < MOTION_AXES; axis++) {
    float v0 = start_velocity[axis];
    if (fabsf(v0) >= 0.9f * MOTION_LIMIT_MARGIN * speed_limit &&
        v0 * (30.0f * delta[axis] * inverse - 18.0f * v0) > 0.0f) {
      return false;
    }
  }
  return true;
}

static void plan(void) {
  float duration = MOTION_FRAME_S;
  for (uint8_t axis = 0; axis < MOTION_AXES; axis++) {
    delta[axis] = target[axis] - position[axis];
    start_velocity[axis] = velocity[axis];
    // The rest-to-rest peaks, 1.875 D/T and 5.7735 D/T^2, give the first guess.
    float distance = fabsf(delta[axis]);
    duration = fmaxf(duration, 1.875f * distance / speed_limit);
    duration = fmaxf(duration, sqrtf(5.7735f * distance / accel_limit));
  }
  for (uint8_t attempt = 0; attempt < 60 && !within_limits(duration); attempt++) {
    duration *= 1.15f;
  }
  plan_duration = ceilf(duration / MOTION_FRAME_S - 1e-3f) * MOTION_FRAME_S;
  plan_time = 0.0f;
  mode = MODE_PLANNED;
}

static void evaluate(float time) {
  float u = time / plan_duration;
  float u2 = u * u, u3 = u2 * u;
  float rest = 1.0f - u3 * (10.0f + u * (-15.0f + 6.0f * u));
  float carry = plan_duration * (u + u3 * (-6.0f + u * (8.0f - 3.0f * u)));
  float s1, s2, h1, h2;
  basis_slopes(u, &s1, &s2, &h1, &h2);
  for (uint8_t axis = 0; axis < MOTION_AXES; axis++) {
    position[axis] = target[axis] - delta[axis] * rest + start_velocity[axis] * carry;
    velocity[axis] = delta[axis] * s1 / plan_duration + start_velocity[axis] * h1;
  }
}

bool motion_tick(void) {
  if (replan) {
    replan = 0;
    plan();
  }
  if (mode == MODE_PLANNED) {
    plan_time += MOTION_FRAME_S;
    if (plan_time >= plan_duration - 1e-4f) {
      memcpy(position, target, sizeof(position));
      memset(velocity, 0, sizeof(velocity));
      mode = MODE_IDLE;
      return true;
    }
    evaluate(plan_time);
  } else if (mode == MODE_FOLLOW) {
    if (!followed) {
      memset(velocity, 0, sizeof(velocity));
      mode = MODE_IDLE;
    }
    followed = 0;
  }
  return false;
}

bool motion_busy(void) { return mode != MODE_IDLE || replan; }
void motion_position(float pose[MOTION_AXES]) { memcpy(pose, position, sizeof(position)); }
void motion_velocity(float out[MOTION_AXES]) { memcpy(out, velocity, sizeof(velocity)); }
void motion_target(float out[MOTION_AXES]) { memcpy(out, target, sizeof(target)); }
float motion_duration(void) { return plan_duration; }
