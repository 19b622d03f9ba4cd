#include "motion.h"

#include <math.h>
#include <string.h>

#include "flashstr.h"

// Streaming is FOLLOWED on the frame a pose came, FOLLOW after it: a frame without a
// new pose in FOLLOW halts the stream.
typedef enum : uint8_t { MODE_IDLE = 0, MODE_PLANNED, MODE_FOLLOW, MODE_FOLLOWED } motion_mode;

typedef struct {
  float delta;           // target - position at the plan's start
  float start_velocity;  // deg/s at the plan's start
  float velocity;        // of the last frame's step
} axis_state;

// All of it, cleared at once by motion_init().
static struct {
  axis_state axes[MOTION_AXES];
  // Poses as arrays, so that readers take them in place.
  float positions[MOTION_AXES], targets[MOTION_AXES];
  // The plan in whole frames, counted exactly (a sum of float frame times drifts).
  uint16_t frame, plan_frames;
  uint8_t mode;
} m;

#define FOR_EACH_AXIS(i) for (uint8_t i = 0; i < MOTION_AXES; i++)

// Out of line: inlined, every caller would hold its own conversion and constant.
OUT_OF_LINE float motion_us_per_deg(int16_t us_deg) { return us_deg * 0.01f; }

uint16_t motion_pulse_us(const motion_servo *servo, float angle) {
  // The offset from zero in whole µs, rounded half up; far out (or NaN) it is clamped
  // before it becomes an integer.
  float offset = motion_us_per_deg(servo->us_deg) * angle;
  int16_t pulse = servo->min;  // NaN too
  if (offset > -4000.0f) {
    pulse = servo->max;
    if (offset < 4000.0f) pulse = (int16_t)(servo->zero + ((int16_t)(offset + 4096.5f) - 4096));
  }
  if (pulse < servo->min) pulse = servo->min;
  if (pulse > servo->max) pulse = servo->max;
  return (uint16_t)pulse;
}

static void halt_at(bool at_target);

void motion_init(const float pose[MOTION_AXES]) {
  memset(&m, 0, sizeof(m));  // idle, no plan
  memcpy(m.targets, pose, sizeof(m.targets));
  halt_at(true);  // at rest at the target
}

// Forward: planned at once, from the position and velocity of the last frame.
static void plan(float speed_limit, float accel_limit);

void motion_move_to(const float target[MOTION_AXES], float speed, float accel) {
  memcpy(m.targets, target, sizeof(m.targets));
  plan(speed, accel);
}

// An axis steps to `next` this frame: its velocity is the step's.
static void step_axis(uint8_t i, float next) {
  m.axes[i].velocity = (next - m.positions[i]) * (1.0f / MOTION_FRAME_S);
  m.positions[i] = next;
}

void motion_follow(const float pose[MOTION_AXES]) {
  FOR_EACH_AXIS(i) {
    step_axis(i, pose[i]);
    m.targets[i] = pose[i];
  }
  m.mode = MODE_FOLLOWED;
}

static void halt_at(bool at_target) {
  if (at_target) {
    memcpy(m.positions, m.targets, sizeof(m.positions));
  } else {
    memcpy(m.targets, m.positions, sizeof(m.targets));
  }
  FOR_EACH_AXIS(i) m.axes[i].velocity = 0.0f;
  m.mode = MODE_IDLE;
}

void motion_stop(void) { halt_at(false); }

// The slopes s', h', s'', h'' at the check points u = k / 16, computed by the compiler:
// planning tries several durations, and evaluating the polynomials at every point of
// every try took most of a frame on the AVR.
static constexpr float slope_s1(float u) { return 30.0f * u * u * (1.0f - u) * (1.0f - u); }
static constexpr float slope_h1(float u) { return 1.0f + u * u * (-18.0f + u * (32.0f - 15.0f * u)); }
static constexpr float slope_s2(float u) { return 60.0f * u * (1.0f - u) * (1.0f - 2.0f * u); }
static constexpr float slope_h2(float u) { return u * (-36.0f + u * (96.0f - 60.0f * u)); }
// Kept as the upper 16 bits of each float (8 bits of mantissa, within 0.4 %: the limit
// margin is 3 %), rounded to nearest; a float is read back by appending two zero bytes.
static constexpr int exponent_of(float a, int e) {
  return a >= 2.0f ? exponent_of(a / 2.0f, e + 1) : a < 1.0f ? exponent_of(a * 2.0f, e - 1) : e;
}
static constexpr float power_of_two(int e) { return e == 0 ? 1.0f : e > 0 ? 2.0f * power_of_two(e - 1) : 0.5f * power_of_two(e + 1); }
static constexpr uint16_t upper_bits(float a, int e) {
  return (uint16_t)(((e + 127) << 7) + (uint16_t)((a / power_of_two(e) - 1.0f) * 128.0f + 0.5f));
}
static constexpr uint16_t half(float f) {
  return f == 0.0f ? 0 : f < 0.0f ? (uint16_t)(0x8000u | upper_bits(-f, exponent_of(-f, 0))) : upper_bits(f, exponent_of(f, 0));
}
#define CHECK_POINT(k) \
  {half(slope_s1((k) / 16.0f)), half(slope_h1((k) / 16.0f)), half(slope_s2((k) / 16.0f)), half(slope_h2((k) / 16.0f))}
// The ends (u = 0 and 1) are left out: there the velocity is v0 and 0 and the
// acceleration 0, always within the limits.
static const uint16_t check_points[MOTION_CHECK_SAMPLES - 1][4] FLASH_ATTR = {
    CHECK_POINT(1),  CHECK_POINT(2),  CHECK_POINT(3),  CHECK_POINT(4),  CHECK_POINT(5),
    CHECK_POINT(6),  CHECK_POINT(7),  CHECK_POINT(8),  CHECK_POINT(9),  CHECK_POINT(10), CHECK_POINT(11),
    CHECK_POINT(12), CHECK_POINT(13), CHECK_POINT(14), CHECK_POINT(15)};
#undef CHECK_POINT

// The limits come with MOTION_LIMIT_MARGIN applied.
static bool within_limits(float duration, float speed_limit, float accel_limit) {
  float inverse = 1.0f / duration;
  // |(D/T s'' + v0 h'') / T| <= accel, as |D/T s'' + v0 h''| <= accel T
  float accel = accel_limit * duration;
  for (const axis_state *a = m.axes; a < m.axes + MOTION_AXES; a++) {
    float d = a->delta * inverse, v0 = a->start_velocity;
    if (fabsf(d) + fabsf(v0) == 0.0f) continue;  // an axis at rest that stays (roll, mostly)
    // Near u = 0, v = v0 + u^2 (30 D/T - 18 v0): a start at or over the limit must
    // not speed up at first, where the samples are too sparse to see it.
    if (fabsf(v0) >= 0.9f * speed_limit && v0 * (30.0f * d - 18.0f * v0) > 0.0f) {
      return false;
    }
    // A start faster than a new, lower limit can only be slowed down, not undone.
    float speed = motion_larger(fabsf(v0) * 1.0001f, speed_limit);
    const uint16_t *slope = &check_points[0][0];  // s', h' (velocity), s'', h'' (acceleration)
    for (uint8_t k = 0; k < 2 * (MOTION_CHECK_SAMPLES - 1); k++, slope += 2) {
      uint16_t halves[2];
      flash_copy(halves, slope, sizeof(halves));
      float pair[2];
      for (uint8_t i = 0; i < 2; i++) {
        uint32_t bits = (uint32_t)halves[i] << 16;
        memcpy(&pair[i], &bits, sizeof(bits));
      }
      if (fabsf(d * pair[0] + v0 * pair[1]) > ((k & 1) ? accel : speed)) return false;
    }
  }
  return true;
}

OUT_OF_LINE float motion_larger(float value, float than) { return value > than ? value : than; }

// The rest-to-rest peaks, 1.875 D/T and 5.7735 D/T^2, give the duration.
float motion_rest_duration(float distance, float speed, float accel) {
  return motion_larger(1.875f * distance / speed, sqrtf(5.7735f * distance / accel));
}

float motion_ease(float u) { return u * u * u * (10.0f + u * (-15.0f + 6.0f * u)); }

static void plan(float speed_limit, float accel_limit) {
  float distance = 0.0f;
  const float *position = m.positions, *target = m.targets;
  for (axis_state *a = m.axes; a < m.axes + MOTION_AXES; a++) {
    a->delta = *target++ - *position++;
    a->start_velocity = a->velocity;
    distance = motion_larger(fabsf(a->delta), distance);
  }
  float duration = motion_larger(motion_rest_duration(distance, speed_limit, accel_limit), MOTION_FRAME_S);
  speed_limit *= MOTION_LIMIT_MARGIN;
  accel_limit *= MOTION_LIMIT_MARGIN;
  for (uint8_t attempt = 0; attempt < 60 && !within_limits(duration, speed_limit, accel_limit); attempt++) {
    duration *= 1.15f;
  }
  // At least 1 (the duration is at least a frame); at most 65535, 21 minutes: only a
  // fast start under a 1 deg/s^2 acceleration could ask for more, and gets that.
  float frames = ceilf(duration / MOTION_FRAME_S - 1e-3f);
  m.plan_frames = frames < 65535.0f ? (uint16_t)frames : 65535u;
  m.frame = 0;
  m.mode = MODE_PLANNED;
}

// The pose of the plan at this frame: q = target - D (1 - s(u)) + v0 T h(u) (motion.h);
// the velocity kept is the one of the frame's step, as the servos see it.
static void evaluate(void) {
  // Both factored through (1 - u)^3: 1 - s(u) = (1 - u)^3 (1 + 3u + 6u^2) and
  // h(u) = u (1 - u)^3 (1 + 3u).
  float u = (float)m.frame / (float)m.plan_frames;
  float left = 1.0f - u, cube = left * left * left, three_u = 3.0f * u;
  float rest = cube * (1.0f + three_u + 6.0f * u * u);
  float carry = m.frame * MOTION_FRAME_S * cube * (1.0f + three_u);  // T u: the time so far
  FOR_EACH_AXIS(i) step_axis(i, m.targets[i] - m.axes[i].delta * rest + m.axes[i].start_velocity * carry);
}

bool motion_tick(void) {
  if (m.mode == MODE_PLANNED) {
    if (++m.frame >= m.plan_frames) {
      halt_at(true);
      return true;
    }
    evaluate();
  } else if (m.mode == MODE_FOLLOWED) {
    m.mode = MODE_FOLLOW;
  } else if (m.mode == MODE_FOLLOW) {
    halt_at(false);
  }
  return false;
}

bool motion_busy(void) { return m.mode != MODE_IDLE; }
const float *motion_positions(void) { return m.positions; }
const float *motion_targets(void) { return m.targets; }
void motion_position(float pose[MOTION_AXES]) { memcpy(pose, m.positions, sizeof(m.positions)); }
void motion_velocity(float velocity[MOTION_AXES]) {
  FOR_EACH_AXIS(i) velocity[i] = m.axes[i].velocity;
}
void motion_target(float target[MOTION_AXES]) { memcpy(target, m.targets, sizeof(m.targets)); }
float motion_duration(void) { return m.plan_frames * MOTION_FRAME_S; }
