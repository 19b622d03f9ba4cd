// Float number policy for kin_planar: radians and millimetres.
// Internal header: included by the solver sources only.
#ifndef HUEPICK_KIN_MATH_FLOAT_H
#define HUEPICK_KIN_MATH_FLOAT_H

#include <math.h>
#include "kinematics.h"
#include "kin_trig.h"

#ifndef KIN_FLOAT_TOLERANCE_MM
#define KIN_FLOAT_TOLERANCE_MM 0.03f  // above the table sine error (0.012 mm on the stretched arm)
#endif
#ifndef KIN_DAMPING_FRACTION
#define KIN_DAMPING_FRACTION 0.005f  // DLS damping as a fraction of the total arm length
#endif
#ifndef KIN_MAX_STEP_RAD
#define KIN_MAX_STEP_RAD 0.35f       // largest joint change per iteration (20 deg)
#endif

#define KIN_DEG_TO_RAD 0.017453292519943f

struct kin_math_float {
  typedef float Angle;
  typedef kin_refining Settling;  // the table sine in the chain can leave a closed-form pose just outside the tolerance
  typedef float Length;

  struct Model {
    float link[3];
    float lower[3], upper[3];
    float damping_squared;
    float error_limit;  // task-space error per step, so far targets do not overshoot
  };

  static uint16_t distance_key(float apart) { return (uint16_t)(apart * 10000.0f); }  // apart <= pi
  static float turn() { return 6.2831853f; }
  static float half_turn() { return 3.14159265f; }
  static float limit_slack() { return 5e-4f; }  // closed-form rounding at a limit (clamped, then refined)
  static float near_limit() { return 0.00873f; }  // 0.5 deg: beyond a limit by rounding, not by geometry
  static float pitch_slack() { return 5e-4f; }  // a requested pitch met within the closed form's rounding

  static float angle_from_degrees(float degrees) { return degrees * KIN_DEG_TO_RAD; }
  static float angle_to_degrees(float radians) { return radians * (1.0f / KIN_DEG_TO_RAD); }
  static float length_from_mm(float mm) { return mm; }
  static float length_to_mm(float length) { return length; }

  static bool init(Model *m, const kin_geometry *g)
  {
    m->link[0] = g->L1;
    m->link[1] = g->L2;
    m->link[2] = g->L3;
    for (uint8_t j = 0; j < 3; ++j) {
      m->lower[j] = angle_from_degrees(g->joint_min[j]);
      m->upper[j] = angle_from_degrees(g->joint_max[j]);
    }
    float total = g->L1 + g->L2 + g->L3;
    m->damping_squared = (KIN_DAMPING_FRACTION * total) * (KIN_DAMPING_FRACTION * total);
    m->error_limit = total / 8;
    return true;
  }

  static float square_sum(float reach, float height) { return reach * reach + height * height; }
  static float distance(float reach, float height) { return sqrtf(reach * reach + height * height); }


  // Tip of the first `links` links (reach, height) and its Jacobian per radian (eq. 41-46).
  static void chain(const Model *m, const float joint[3], uint8_t links, float position[2],
                    float jacobian[2][3])
  {
    float along_sin[3], along_cos[3];
    float absolute = 0;
    for (uint8_t k = 0; k < links; ++k) {
      absolute += joint[k];
      float s, c;
      kin_trig_fast_sincos(absolute, &s, &c);
      along_sin[k] = m->link[k] * s;
      along_cos[k] = m->link[k] * c;
    }
    float tail_sin = 0, tail_cos = 0;
    for (int8_t k = (int8_t)(links - 1); k >= 0; --k) {
      tail_sin += along_sin[k];
      tail_cos += along_cos[k];
      jacobian[0][k] = tail_cos;
      jacobian[1][k] = -tail_sin;
    }
    position[0] = tail_sin;
    position[1] = tail_cos;
  }

  // One damped-least-squares step: J^T (J J^T + lambda^2 I)^-1 e, error and step clamped.
  static void dls_step(const Model *m, float jacobian[2][3], uint8_t columns, const float error[2],
                       float step[3])
  {
    float e0 = error[0], e1 = error[1];
    float size = sqrtf(e0 * e0 + e1 * e1);
    if (size > m->error_limit) {
      e0 *= m->error_limit / size;
      e1 *= m->error_limit / size;
    }
    float a00 = m->damping_squared, a01 = 0, a11 = m->damping_squared;
    for (uint8_t j = 0; j < columns; ++j) {
      a00 += jacobian[0][j] * jacobian[0][j];
      a01 += jacobian[0][j] * jacobian[1][j];
      a11 += jacobian[1][j] * jacobian[1][j];
    }
    float inverse_det = 1.0f / (a00 * a11 - a01 * a01);
    float y0 = (a11 * e0 - a01 * e1) * inverse_det;
    float y1 = (a00 * e1 - a01 * e0) * inverse_det;
    float largest = 0;
    for (uint8_t j = 0; j < 3; ++j) {
      step[j] = j < columns ? jacobian[0][j] * y0 + jacobian[1][j] * y1 : 0.0f;
      if (fabsf(step[j]) > largest) largest = fabsf(step[j]);
    }
    if (largest > KIN_MAX_STEP_RAD)
      for (uint8_t j = 0; j < 3; ++j) step[j] *= KIN_MAX_STEP_RAD / largest;
  }

  static bool within_tolerance(const Model *, const float error[2], uint8_t tolerances)
  {
    float limit = KIN_FLOAT_TOLERANCE_MM * tolerances;
    return error[0] * error[0] + error[1] * error[1] <= limit * limit;
  }

  // Angle from vertical of the direction to (reach, height).
  static float aim(float reach, float height) { return atan2f(reach, height); }

  // The point `length` out along `angle` (from vertical): (reach, height).
  // libm here, not the table: at full stretch the table's 1e-5 mm-scale error would put
  // the wrist point beyond reach.
  static void polar(float length, float angle, float *reach, float *height)
  {
    *reach = length * sinf(angle);
    *height = length * cosf(angle);
  }

  static void wrist_offset(const Model *m, float sum, float *reach, float *height)
  {
    polar(m->link[2], sum, reach, height);
  }

  // Squared shoulder-wrist distance with the elbow at `elbow`.
  static float elbow_distance_squared(const Model *m, float elbow)
  {
    float s, c;
    kin_trig_fast_sincos(elbow, &s, &c);
    return m->link[0] * m->link[0] + m->link[1] * m->link[1] + 2 * m->link[0] * m->link[1] * c;
  }

  // Closed-form 2-link solution for the wrist point (angles from vertical), in the
  // half-angle form of the cosine rule: elbow = 2 atan2(sqrt A, sqrt B) with
  // A = (l1 + l2)^2 - d^2, B = d^2 - (l1 - l2)^2, well conditioned at stretch and fold.
  // Positive elbow: shoulder = aim - offset; the other branch mirrors both signs.
  static bool two_link_lengths(float l1, float l2, float reach, float height, float *aim, float *offset,
                               float *elbow)
  {
    float distance_squared = reach * reach + height * height;
    float to_stretch = (l1 + l2) * (l1 + l2) - distance_squared;
    float to_fold = distance_squared - (l1 - l2) * (l1 - l2);
    // Rounding may put a fully stretched (or folded) wrist point a hair beyond reach.
    const float slack = 1e-5f * (l1 + l2) * (l1 + l2);
    if (to_stretch < -slack || to_fold < -slack) return false;
    if (to_stretch < 0) to_stretch = 0;
    if (to_fold < 0) to_fold = 0;
    *elbow = 2 * atan2f(sqrtf(to_stretch), sqrtf(to_fold));
    float s, c;
    kin_trig_fast_sincos(*elbow, &s, &c);
    *offset = atan2f(l2 * s, l1 + l2 * c);
    *aim = atan2f(reach, height);
    return true;
  }

  static bool two_link(const Model *m, float reach, float height, float *aim, float *offset, float *elbow)
  {
    return two_link_lengths(m->link[0], m->link[1], reach, height, aim, offset, elbow);
  }
};

#endif
