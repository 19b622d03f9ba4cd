// Pieces shared by the float and fixed-point solvers (kinematics.cpp), and the
// world-level solve written once for both number policies.
// Internal header: included by the solver sources only.
#ifndef HUEPICK_KIN_INTERNAL_H
#define HUEPICK_KIN_INTERNAL_H

#include <string.h>
#include "kinematics.h"
#include "kin_planar.h"

#ifndef KIN_AXIS_RADIUS_MM
#define KIN_AXIS_RADIUS_MM 0.05f  // closer than this to the base axis, the base angle is kept
#endif
#ifndef KIN_ACCEPT_MM
#define KIN_ACCEPT_MM 0.5f       // a solution farther than this from the target is never ok
#endif

// The exponent byte of a float's bits (255: NaN or infinity), put together from its two top
// bytes: a plain `bits >> 23` is a 23-step shift loop on the AVR.
static inline uint8_t kin_float_exponent(uint32_t bits)
{
  return (uint8_t)((uint8_t)((uint8_t)(bits >> 24) << 1) | (uint8_t)((uint8_t)(bits >> 16) >> 7));
}

// The planar problem of one base orientation.
typedef struct {
  float base;               // deg
  float reach;              // signed: negative leans back over the base
  float toward_x, toward_y; // world direction of positive reach (unit vector)
} kin_orientation;

// Validates geometry, target and warm pose (KIN_BAD_INPUT), then the table (KIN_BELOW_TABLE).
kin_status kin_check_input(const kin_geometry *geometry, const kin_target *target, const kin_pose *warm);

// The base angle over the axis, where every angle faces the target: the warm pose's
// (or 0), moved into the base range.
float kin_axis_base(const kin_geometry *geometry, const kin_pose *warm);

// Validates as kin_check_input, and finds up to two base orientations
// (facing the target, or turned half a turn and leaning back). Returns KIN_OK or the
// refusal; on KIN_OK, *count is 1 or 2, the preferred orientation first.
kin_status kin_prepare(const kin_geometry *geometry, const kin_target *target, const kin_pose *warm,
                       kin_orientation orientation[2], uint8_t *count);

// Why a planar problem with no solution has none.
kin_status kin_classify_failure(const kin_geometry *geometry, const kin_target *target, float reach,
                                uint8_t came_close);

// Fills the result from solved angles and the tip's achieved reach and height (the
// solver's own forward kinematics): world position, pitch, residual. Demotes a solution
// that misses the target by more than KIN_ACCEPT_MM.
kin_status kin_finish(const kin_geometry *geometry, const kin_target *target, const kin_orientation *orientation,
                      const float joint_deg[KIN_JOINTS], float reach, float height, uint8_t iterations,
                      kin_result *result);

float kin_goal_pitch(const kin_geometry *geometry, const kin_target *target);

template <class M>
static void kin_make_problem(const typename M::Model *model, const kin_geometry *geometry,
                             const kin_target *target, const kin_pose *warm, float reach,
                             typename kin_planar<M>::problem *problem)
{
  memset(problem, 0, sizeof(*problem));
  problem->model = model;
  problem->reach = M::length_from_mm(reach);
  problem->height = M::length_from_mm(target->z - geometry->base_h);
  problem->goal_sum = M::angle_from_degrees(kin_goal_pitch(geometry, target) + 90.0f);
  problem->has_pitch = target->has_pitch ? 1 : 0;
  if (warm) problem->warm_elbow = warm->joint[1] >= 0 ? 1 : -1;
}

template <class M>
static kin_status kin_report(const typename kin_planar<M>::problem *problem, const kin_geometry *geometry,
                             const kin_target *target, const kin_orientation *orientation,
                             const typename M::Angle joint[KIN_JOINTS], uint8_t iterations, kin_result *result)
{
  float joint_deg[KIN_JOINTS];
  for (uint8_t j = 0; j < KIN_JOINTS; ++j) joint_deg[j] = M::angle_to_degrees(joint[j]);
  return kin_finish(geometry, target, orientation, joint_deg, M::length_to_mm(problem->tip[0]),
                    M::length_to_mm(problem->tip[1]), iterations, result);
}

template <class M>
static kin_status kin_solve_with(const kin_geometry *geometry, const kin_target *target,
                                 const kin_pose *warm, kin_result *result)
{
  memset(result, 0, sizeof(*result));
  kin_orientation orientation[2];
  uint8_t count = 0;
  kin_status status = kin_prepare(geometry, target, warm, orientation, &count);
  typename M::Model model;
  if (status == KIN_OK && !M::init(&model, geometry)) status = KIN_BAD_INPUT;
  if (status != KIN_OK) {
    result->status = status;
    return status;
  }
  uint8_t iterations = 0;
  uint8_t came_close = 0;
  for (uint8_t i = 0; i < count; ++i) {
    typename kin_planar<M>::problem problem;
    kin_make_problem<M>(&model, geometry, target, warm, orientation[i].reach, &problem);
    typename M::Angle joint[KIN_JOINTS];
    bool solved = kin_planar<M>::solve(&problem, joint);
    iterations = (uint8_t)(iterations + problem.iterations < 255 ? iterations + problem.iterations : 255);
    came_close |= problem.came_close;
    if (solved) return kin_report<M>(&problem, geometry, target, &orientation[i], joint, iterations, result);
  }
  result->iterations = iterations;
  result->status = kin_classify_failure(geometry, target, orientation[0].reach, came_close);
  return result->status;
}

#endif
