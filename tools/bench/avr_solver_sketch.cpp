// IK cycle benchmark for the ATmega328P, run in tools/sim's simulated Uno by tools/bench/bench-avr.
//
// Targets come from forward kinematics of random poses inside the joint limits (a fixed-seed
// PRNG), so every one is reachable. Each solve is wrapped in cycle marks (GPIOR0 / GPIOR1);
// the simulator times them. Region ids: 10 + 10 * solver + 2 * pitch_free + warm, with
// solver 0 = closed form in float, 1 = closed form in fixed point, 2 = the Jacobian
// iteration in float, 3 = the Jacobian iteration in fixed point. Cold solves start from
// nothing; warm solves retarget from the cold solution to a pose a few degrees away, as a
// move does mid-motion. Region LINE_REGION times Cartesian frames (kin_line_step; + 1 the
// fixed-point kin_fixed_line_step): vertical lines of a pick's descent, each frame given
// the line's next point 2 mm on, as the firmware's line follower calls it.
// Results (how many succeeded, worst residual) go out on the UART as JSON.
#include <avr/interrupt.h>
#include <avr/io.h>
#include <avr/sleep.h>
#include <stdint.h>
#include <stdlib.h>
#include <util/delay.h>

#include "cyclemark.h"
#include "kinematics.h"
#include "kin_jacobian_fixed.h"

#ifndef BENCH_TARGETS
#define BENCH_TARGETS 1000
#endif

static uint32_t prng_state = 0x2545F491UL;

static uint32_t prng_next() {  // xorshift32
  prng_state ^= prng_state << 13;
  prng_state ^= prng_state >> 17;
  prng_state ^= prng_state << 5;
  return prng_state;
}

static float prng_uniform(float lo, float hi) { return lo + (hi - lo) * (prng_next() & 0xFFFF) / 65535.0f; }

static void uart_init() {
  UBRR0H = 0;
  UBRR0L = 16;  // 115200 baud at 16 MHz with U2X, as Arduino's Serial
  UCSR0A = 1 << U2X0;
  UCSR0B = 1 << TXEN0;
  UCSR0C = (1 << UCSZ01) | (1 << UCSZ00);
}

static void uart_put(char c) {
  while (!(UCSR0A & (1 << UDRE0))) {
  }
  UDR0 = c;
}

static void uart_print(const char *text) {
  while (*text) uart_put(*text++);
}

static void uart_print_long(long value) {
  char digits[12];
  ltoa(value, digits, 10);
  uart_print(digits);
}

#define LINE_REGION 50
#define LINE_FRAME_MM 2.0f  // 100 mm/s at 50 frames a second
#define LINE_LENGTH_MM 40.0f
#define LINE_TRIES 200      // random starts, of which those whose whole line is reachable run

typedef kin_status (*solver_fn)(const kin_geometry *, const kin_target *, const kin_pose *, kin_result *);

static kin_status solve_jacobian(const kin_geometry *g, const kin_target *t, const kin_pose *warm, kin_result *r) {
  return kin_solve_with(KIN_SOLVER_JACOBIAN, g, t, warm, r);
}

static kin_pose random_pose(const kin_geometry *g) {
  kin_pose pose;
  pose.base = prng_uniform(g->base_min, g->base_max);
  for (uint8_t j = 0; j < KIN_JOINTS; j++) pose.joint[j] = prng_uniform(g->joint_min[j], g->joint_max[j]);
  return pose;
}

static float clamp(float v, float lo, float hi) { return v < lo ? lo : (v > hi ? hi : v); }

// A pose whose tip is above the table (a reachable target), and its target.
static void reachable_target(const kin_geometry *g, kin_pose *pose, kin_target *target, uint8_t pitch_free) {
  do {
    *pose = random_pose(g);
    kin_world_fk(g, pose, &target->x, &target->y, &target->z);
  } while (target->z < 5.0f);
  target->pitch = pose->joint[0] + pose->joint[1] + pose->joint[2] - 90.0f;
  target->has_pitch = !pitch_free;
}

static void nearby_target(const kin_geometry *g, const kin_pose *from, kin_target *target, uint8_t pitch_free) {
  kin_pose pose;
  do {
    pose.base = clamp(from->base + prng_uniform(-3, 3), g->base_min, g->base_max);
    for (uint8_t j = 0; j < KIN_JOINTS; j++)
      pose.joint[j] = clamp(from->joint[j] + prng_uniform(-3, 3), g->joint_min[j], g->joint_max[j]);
    kin_world_fk(g, &pose, &target->x, &target->y, &target->z);
  } while (target->z < 5.0f);
  target->pitch = pose.joint[0] + pose.joint[1] + pose.joint[2] - 90.0f;
  target->has_pitch = !pitch_free;
}

typedef struct {
  long ok, failed;
  float worst_residual;
} tally;

static void count(tally *t, kin_status status, const kin_result *result) {
  if (status == KIN_OK) {
    t->ok++;
    if (result->residual > t->worst_residual) t->worst_residual = result->residual;
  } else {
    t->failed++;
  }
}

static void report(const char *solver, uint8_t pitch_free, const char *start, const tally *t, uint8_t region) {
  uart_print("{\"solver\":\"");
  uart_print(solver);
  uart_print(pitch_free ? "\",\"pitch\":\"free\"" : "\",\"pitch\":\"given\"");
  uart_print(",\"start\":\"");
  uart_print(start);
  uart_print("\",\"region\":");
  uart_print_long(region);
  uart_print(",\"ok\":");
  uart_print_long(t->ok);
  uart_print(",\"failed\":");
  uart_print_long(t->failed);
  uart_print(",\"worst_residual_um\":");
  uart_print_long((long)(t->worst_residual * 1000.0f));
  uart_print("}\n");
}

static void run_solver(const kin_geometry *g, solver_fn solve, uint8_t solver_index, const char *name,
                       uint8_t pitch_free) {
  uint8_t cold_region = 10 + 10 * solver_index + 2 * pitch_free, warm_region = cold_region + 1;
  tally cold = {0, 0, 0}, warm = {0, 0, 0};
  prng_state = 0x2545F491UL + pitch_free;  // both solvers see the same targets
  for (uint16_t i = 0; i < BENCH_TARGETS; i++) {
    kin_pose truth;
    kin_target target;
    kin_result result;
    reachable_target(g, &truth, &target, pitch_free);
    CYCLE_MARK_BEGIN(cold_region);
    kin_status status = solve(g, &target, 0, &result);
    CYCLE_MARK_END(cold_region);
    count(&cold, status, &result);
    kin_pose start = status == KIN_OK ? result.pose : truth;
    nearby_target(g, &start, &target, pitch_free);
    CYCLE_MARK_BEGIN(warm_region);
    status = solve(g, &target, &start, &result);
    CYCLE_MARK_END(warm_region);
    count(&warm, status, &result);
  }
  report(name, pitch_free, "cold", &cold, cold_region);
  report(name, pitch_free, "warm", &warm, warm_region);
}

// Vertical descents from random reachable points, the pitch held, frame by frame.
// The float line step, or with `fixed` the fixed-point one (region LINE_REGION + 1).
static void run_lines(const kin_geometry *g, bool fixed) {
  tally frames = {0, 0, 0};
  long lines = 0, finished = 0;
  prng_state = 0x5EED1234UL;
  for (uint16_t i = 0; i < LINE_TRIES; i++) {
    kin_pose pose;
    kin_target target;
    reachable_target(g, &pose, &target, 0);
    if (target.z < LINE_LENGTH_MM + 5.0f) continue;
    kin_tip from, goal;
    kin_tip_of(g, &pose, &from);
    goal = from;
    goal.z -= LINE_LENGTH_MM;
    // From the closed form's pose (its elbow side), not the random one; a line that runs out
    // of reach on the way ends at its first refused frame.
    kin_result start;
    if (kin_solve(g, &target, 0, &start) != KIN_OK) continue;
    pose = start.pose;
    ++lines;
    for (uint8_t frame = 0; frame < 2 * LINE_LENGTH_MM / LINE_FRAME_MM; frame++) {
      kin_pose next;
      kin_result unused;
      // The line's next point each frame, as the firmware's line follower passes it.
      kin_tip point = goal;
      const float done = (frame + 1) * LINE_FRAME_MM;
      if (done < LINE_LENGTH_MM) point.z = from.z - done;
      CYCLE_MARK_BEGIN(LINE_REGION + fixed);
      kin_status status = fixed ? kin_fixed_line_step(g, &pose, &point, &next) : kin_line_step(g, &pose, &point, &next);
      CYCLE_MARK_END(LINE_REGION + fixed);
      unused.residual = 0;
      count(&frames, status, &unused);
      if (status != KIN_OK) break;
      kin_tip at;
      // The line's end, by each format's own forward kinematics: the float step ends within
      // KIN_LINE_TOLERANCE_MM of it, the fixed one within its table trigonometry's 0.05 mm.
      if (fixed) kin_fixed_tip_of(g, &next, &at);
      else kin_tip_of(g, &next, &at);
      pose = next;
      if (at.z <= goal.z + (fixed ? 0.05f : KIN_LINE_TOLERANCE_MM)) {
        ++finished;
        break;
      }
    }
  }
  uart_print(fixed ? "{\"format\":\"fixed\",\"lines\":" : "{\"format\":\"float\",\"lines\":");
  uart_print_long(lines);
  uart_print(",\"finished\":");
  uart_print_long(finished);
  uart_print(",\"frames\":");
  uart_print_long(frames.ok);
  uart_print(",\"failed\":");
  uart_print_long(frames.failed);
  uart_print(",\"region\":");
  uart_print_long(LINE_REGION + fixed);
  uart_print("}\n");
}

int main() {
  uart_init();
  kin_geometry geometry;
  kin_default_geometry(&geometry);
  uart_print("{\"event\":\"boot\",\"fw\":\"bench_ik\"}\n");
  for (uint8_t pitch_free = 0; pitch_free < 2; pitch_free++) {
    run_solver(&geometry, kin_solve, 0, "closed/float", pitch_free);
    run_solver(&geometry, kin_solve_fixed, 1, "closed/fixed", pitch_free);
    run_solver(&geometry, solve_jacobian, 2, "jacobian/float", pitch_free);
    run_solver(&geometry, kin_fixed_jacobian_solve, 3, "jacobian/fixed", pitch_free);
  }
  run_lines(&geometry, false);
  run_lines(&geometry, true);
  uart_print("{\"event\":\"done\"}\n");
  _delay_ms(2);  // let the last bytes leave a real UART
  cli();
  sleep_enable();
  sleep_cpu();  // the simulator ends the run here
  return 0;
}
