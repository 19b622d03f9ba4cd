// Cycle benchmark of kin_solve_fixed as the firmware links it (tools/build-firmware: LTO,
// --gc-sections, every firmware library), run in the simulated Uno:
//   tools/build-firmware --src tools/bench_ik/avr --out /tmp/kinbench -D HUEPICK_CYCLE_MARKS
//   tools/uno-sim --stats /tmp/kinbench/stats.jsonl /tmp/kinbench/firmware.elf
// Regions: 40 + 2 * pitch_free + warm over BENCH_TARGETS random reachable targets (tip at
// least 5 mm above the table), then the kernels a solve is made of (50..55). The UART
// gets one JSON line per run with the solver's own verdicts; failures are printed with
// the target's float bits, to replay them natively.
#include <Arduino.h>
#include <avr/interrupt.h>
#include <avr/sleep.h>
#include <stdint.h>
#include <stdlib.h>
#include <string.h>

#include "cyclemark.h"
#include "kin_trig.h"
#include "kinematics.h"

#ifndef BENCH_TARGETS
#define BENCH_TARGETS 1000
#endif

static uint32_t bench_random_state = 0x2545F491UL;

static uint32_t bench_random()  // xorshift32
{
  bench_random_state ^= bench_random_state << 13;
  bench_random_state ^= bench_random_state >> 17;
  bench_random_state ^= bench_random_state << 5;
  return bench_random_state;
}

static float bench_uniform(float low, float high) { return low + (high - low) * (bench_random() & 0xFFFF) / 65535.0f; }

static void bench_pose_target(const kin_geometry *g, kin_pose *pose, kin_target *target)
{
  do {
    pose->base = bench_uniform(g->base_min, g->base_max);
    for (uint8_t j = 0; j < KIN_JOINTS; ++j) pose->joint[j] = bench_uniform(g->joint_min[j], g->joint_max[j]);
    kin_world_fk(g, pose, &target->x, &target->y, &target->z);
  } while (target->z < 5.0f);
  target->pitch = pose->joint[0] + pose->joint[1] + pose->joint[2] - 90.0f;
}

static void bench_print_bits(float value)
{
  uint32_t bits;
  memcpy(&bits, &value, sizeof(bits));
  Serial.print(bits, HEX);
  Serial.print(' ');
}

static void bench_run(const kin_geometry *g, uint8_t pitch_free)
{
  const uint8_t cold_region = 40 + 2 * pitch_free, warm_region = cold_region + 1;
  uint16_t cold_ok = 0, warm_ok = 0;
  float worst = 0;
  bench_random_state = 0x2545F491UL + pitch_free;
  for (uint16_t i = 0; i < BENCH_TARGETS; ++i) {
    kin_pose truth;
    kin_target target;
    kin_result result;
    bench_pose_target(g, &truth, &target);
    target.has_pitch = !pitch_free;
    CYCLE_MARK_BEGIN(cold_region);
    kin_status status = kin_solve_fixed(g, &target, 0, &result);
    CYCLE_MARK_END(cold_region);
    if (status == KIN_OK) {
      ++cold_ok;
      if (result.residual > worst) worst = result.residual;
    }
    // Warm: retarget from a pose 3 degrees away on every axis, as mid-motion.
    kin_pose start = truth;
    for (uint8_t j = 0; j < KIN_JOINTS; ++j) start.joint[j] += bench_uniform(-3, 3);
    CYCLE_MARK_BEGIN(warm_region);
    status = kin_solve_fixed(g, &target, &start, &result);
    CYCLE_MARK_END(warm_region);
    if (status == KIN_OK) {
      ++warm_ok;
    } else {
      Serial.print(F("{\"failed\":\""));
      bench_print_bits(target.x);
      bench_print_bits(target.y);
      bench_print_bits(target.z);
      bench_print_bits(target.pitch);
      Serial.print(target.has_pitch);
      Serial.println(F("\"}"));
    }
  }
  Serial.print(F("{\"solver\":\"fixed\",\"pitch\":\""));
  Serial.print(pitch_free ? F("free") : F("given"));
  Serial.print(F("\",\"targets\":"));
  Serial.print(BENCH_TARGETS);
  Serial.print(F(",\"cold_ok\":"));
  Serial.print(cold_ok);
  Serial.print(F(",\"warm_ok\":"));
  Serial.print(warm_ok);
  Serial.print(F(",\"worst_residual_mm\":"));
  Serial.print(worst, 3);
  Serial.println('}');
}

// The kernels, 200 calls each on varied inputs; `sink` keeps the calls from being dropped.
static volatile int32_t bench_sink;

static void bench_kernels()
{
  for (uint8_t n = 0; n < 200; ++n) {
    const int32_t a = (int32_t)(bench_random() & 0x3FFF) - 0x2000, b = (int32_t)(bench_random() & 0x3FFF) + 1;
    CYCLE_MARK_BEGIN(50);
    bench_sink = kin_trig_atan2(a, b);
    CYCLE_MARK_END(50);
    CYCLE_MARK_BEGIN(51);
    bench_sink = (int32_t)kin_trig_isqrt((uint32_t)(a * a) + (uint32_t)(b * b));
    CYCLE_MARK_END(51);
    CYCLE_MARK_BEGIN(52);
    bench_sink = kin_trig_sin_q15(a * 64);
    CYCLE_MARK_END(52);
    const float degrees = (float)a * 0.01f;
    CYCLE_MARK_BEGIN(53);
    bench_sink = (int32_t)(degrees * KIN_TRIG_UNITS_PER_DEGREE + 0.5f);
    CYCLE_MARK_END(53);
    CYCLE_MARK_BEGIN(54);
    bench_sink = (a << 15) / b;
    CYCLE_MARK_END(54);
  }
}

void setup()
{
  Serial.begin(115200);
  kin_geometry geometry;
  kin_default_geometry(&geometry);
  Serial.println(F("{\"event\":\"boot\",\"fw\":\"kin_bench\"}"));
  bench_run(&geometry, 0);
  bench_run(&geometry, 1);
  bench_kernels();
  Serial.println(F("{\"event\":\"done\"}"));
  Serial.flush();
  cli();
  sleep_enable();
  sleep_cpu();  // the simulator ends the run here
}

void loop() {}
