// Cycle markers for the simulator's timing measurements.
//
// With HUEPICK_CYCLE_MARKS defined on an AVR build, CYCLE_MARK_BEGIN(id) writes id to
// GPIOR0 and CYCLE_MARK_END(id) writes id to GPIOR1: a simavr harness watching those two
// I/O registers sees the cycle count at which each marked section starts and ends.
// A write to a GPIOR is a single `out` instruction, so the marks barely disturb timing.
// Everywhere else the macros compile to nothing.
//
// Marker ids (keep this table in step with the simulator):
//   1  CYCLE_MARK_LINE    handling one received line, reply included (controller)
//   2  CYCLE_MARK_IK      one inverse kinematics solve (controller, pick)
//   3  CYCLE_MARK_MOTION  one motion tick: planning, evaluation, pulse writes (controller)
#ifndef HUEPICK_CYCLEMARK_H
#define HUEPICK_CYCLEMARK_H

#define CYCLE_MARK_LINE 1
#define CYCLE_MARK_IK 2
#define CYCLE_MARK_MOTION 3

#if defined(__AVR__) && defined(HUEPICK_CYCLE_MARKS)
#include <avr/io.h>
#define CYCLE_MARK_BEGIN(id) (GPIOR0 = (uint8_t)(id))
#define CYCLE_MARK_END(id) (GPIOR1 = (uint8_t)(id))
#else
#define CYCLE_MARK_BEGIN(id) ((void)0)
#define CYCLE_MARK_END(id) ((void)0)
#endif

#endif
