// Float number policy for kin_jacobian (kin_jacobian.h): joints in degrees, lengths in
// millimetres, the chain and its Jacobian from kin_chain_tails, the damped step of
// kinematics.cpp. kin_planar_newton is its Newton iteration, out of line in
// kinematics.cpp, which kin_solve_dls shares. Internal header: included by the solver
// sources only.
#ifndef HUEPICK_KIN_JACOBIAN_FLOAT_H
#define HUEPICK_KIN_JACOBIAN_FLOAT_H

#include <math.h>
#include <stdint.h>
#include <string.h>

#include "kinematics.h"
#include "kin_internal.h"
#include "kin_jacobian.h"
#include "kin_math_float.h"

#ifndef KIN_JACOBIAN_DAMPING_MM
#define KIN_JACOBIAN_DAMPING_MM 1.0f     // lambda: below this singular value a direction is damped
#endif

// The dot product of `count` elements of u, `stride` apart, with the first `count` of v.
float kin_dot(const float u[], uint8_t stride, const float v[], uint8_t count);
// joint += J^T (J J^T + damping I)^-1 e (deg) for a 2x3 planar Jacobian J (per radian; a
// zeroed column steps 0), each joint's change clamped.
void kin_damped_step(const float jacobian[2][KIN_JOINTS], const float error[2], float damping,
                     float joint[KIN_JOINTS]);

struct kin_jacobian_float {
  typedef float Angle;      // deg
  typedef float Length;     // mm
  typedef float Tolerance;  // mm^2: the square of the error it stops within
  typedef kin_geometry Limits;

  struct Chain {
    float link[3];  // L1, L2, and L3 (0 when pinned)
    float damping;  // lambda^2 (mm^2) of the damped pseudo-inverse
  };
  struct Input {
    const kin_geometry *geometry;
  };
  struct Orientation {
    float base, reach;  // deg; the signed reach in the arm's plane (mm)
  };

  // The Newton iteration's kernels.
  enum { keeps_last_error = 0 };  // the result is the forward kinematics of its pose
  static float wrap(float a) { return kin_wrap(a, 180.0f); }
  static float clamp(const kin_geometry *g, uint8_t j, float a) { return kin_clamp(a, g->joint_min[j], g->joint_max[j]); }
  static bool held(float inside, float a) { return fabsf(inside - a) > KIN_RANGE_SLACK_DEG; }

  // The error, and the Jacobian: d(reach, height)/d joint k = (height, -reach) of the chain
  // from joint k on, paper eq. 41-46, the tails of kin_chain_tails. The damped step
  // J^T (J J^T + damping I)^-1 e is the same with J's rows and e's swapped, or one row's
  // sign flipped in both: so J is the tails as they are, (reach; height), and e is the
  // height's miss negated, then the reach's.
  static void chain(const Chain *c, const float joint[KIN_JOINTS], const float goal[2], float error[2],
                    float jacobian[2][KIN_JOINTS])
  {
    kin_chain_tails(c->link, joint, KIN_DEG, jacobian);
    error[0] = jacobian[1][0] - goal[1];
    error[1] = goal[0] - jacobian[0][0];
  }
  static bool close(const float error[2], float tolerance_squared)
  {
    return kin_dot(error, 1, error, 2) <= tolerance_squared;
  }
  static float mirrored_shoulder(const float goal[2], float shoulder)
  {
    return atan2f(goal[0], goal[1]) * (2.0f / KIN_DEG) - shoulder;
  }
  static void step(const Chain *c, float jacobian[2][KIN_JOINTS], float error[2], float joint[KIN_JOINTS])
  {
    kin_damped_step(jacobian, error, c->damping, joint);
  }
  template <class Aim>
  static kin_status newton(Input *in, const Aim *aim, float joint[KIN_JOINTS], uint8_t *iterations);

  // The solvers' kernels: conversions (none), the orientation, the aim, the result.
  static float degrees(float deg) { return deg; }
  static float magnitude(float v) { return fabsf(v); }
  // The elbow on its other side: the signs differ and both lie more than KIN_ELBOW_SIDE_DEG
  // from straight. Read from the bits (a finite float's magnitude orders as its other 31
  // bits do): integer tests, no float calls.
  static bool crossed(float before, float after)
  {
    const uint32_t a = kin_float_bits(before), b = kin_float_bits(after), side = kin_float_bits(KIN_ELBOW_SIDE_DEG);
    return (int32_t)(a ^ b) < 0 && (a & 0x7FFFFFFFul) > side && (b & 0x7FFFFFFFul) > side;
  }
  static float base_of(const kin_pose *from) { return from ? from->base : 0.0f; }
  static float base_angle(const Orientation *o) { return o->base; }
  static kin_status read(const kin_geometry *g, const kin_target *target, const kin_pose *from, Input *in)
  {
    in->geometry = g;
    return kin_check(g, target, from);
  }
  static bool orient(const kin_geometry *g, const kin_target *target, const kin_pose *from, const Input *,
                     uint8_t turned, Orientation *o)
  {
    return kin_orient(g, &target->x, from, turned, &o->base, &o->reach);
  }
  static void goal(const kin_geometry *g, const kin_target *target, const Input *, const Orientation *o, float goal[2])
  {
    goal[0] = o->reach;
    goal[1] = target->z - g->base_h;
  }
  static void chain_of(const kin_geometry *g, const Input *, Chain *c)
  {
    memcpy(c->link, &g->L1, sizeof(c->link));
    c->damping = KIN_JACOBIAN_DAMPING_MM * KIN_JACOBIAN_DAMPING_MM;
  }
  static float goal_sum(const kin_target *target, const Input *) { return target->pitch + 90.0f; }
  static void last_link(const Chain *c, float sum, float offset[2])
  {
    kin_math_float::polar(c->link[2], sum * KIN_DEG, &offset[0], &offset[1]);
  }
  static void without_last_link(Chain *c) { c->link[2] = 0; }
  static float tolerance(bool line)
  {
    return line ? KIN_LINE_TOLERANCE_MM * KIN_LINE_TOLERANCE_MM : KIN_JACOBIAN_TOLERANCE_MM * KIN_JACOBIAN_TOLERANCE_MM;
  }
  // The iteration works on the result's joints themselves, in degrees.
  static float *working_joints(Input *, kin_pose *pose) { return pose->joint; }
  static void joints_of(const kin_pose *from, float joint[KIN_JOINTS]) { memcpy(joint, from->joint, sizeof(from->joint)); }
  static kin_status closed(const kin_geometry *g, const kin_target *target, const kin_pose *from)
  {
    kin_result closed;
    return kin_solve(g, target, from, &closed);
  }
  // The joints are in the pose already (working_joints).
  static void pose_of(const Orientation *o, const Input *, kin_pose *pose) { pose->base = o->base; }
  // The tip of the pose by the forward kinematics, and its miss.
  template <class Run>
  static kin_status report(const kin_geometry *g, const kin_target *target, const Run *r, kin_result *result)
  {
    pose_of(&r->orientation, &r->in, &result->pose);
    kin_tip tip;
    kin_tip_of(g, &result->pose, &tip);
    float squares = 0;
    for (uint8_t k = 0; k < 3; ++k) {
      const float miss = (&tip.x)[k] - (&target->x)[k];
      (&result->x)[k] = (&tip.x)[k];
      squares += miss * miss;
    }
    result->pitch = tip.pitch;
    result->residual = sqrtf(squares);
    return KIN_OK;
  }
};

typedef kin_jacobian<kin_jacobian_float> kin_float_jacobian;
typedef kin_float_jacobian::aim kin_planar_aim;

// kin_jacobian's Newton iteration in float, shared by kin_solve_dls and the Jacobian solvers.
kin_status kin_planar_newton(const kin_geometry *g, const kin_planar_aim *aim, float joint[KIN_JOINTS],
                             uint8_t *iterations);

template <class Aim>
kin_status kin_jacobian_float::newton(Input *in, const Aim *aim, float joint[KIN_JOINTS], uint8_t *iterations)
{
  return kin_planar_newton(in->geometry, aim, joint, iterations);
}

#endif
