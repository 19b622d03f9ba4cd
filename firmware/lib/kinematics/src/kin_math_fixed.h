// Fixed-point number policy for kin_planar: binary angles (kin_trig.h) and lengths in
// Q5 millimetres (1/32 mm) in int32_t. Every product fits 32 bits for arms up to 512 mm
// in total. The table trigonometry keeps a closed-form pose within the tolerance without
// polishing. Divisions: the three atan2 of each 2-link solution.
// Internal header: included by the solver sources only.
#ifndef HUEPICK_KIN_MATH_FIXED_H
#define HUEPICK_KIN_MATH_FIXED_H

#include "kinematics.h"
#include "kin_trig.h"

#ifndef KIN_FIXED_TOLERANCE_MM
#define KIN_FIXED_TOLERANCE_MM 0.1f
#endif
#define KIN_FIXED_LENGTH_BITS 5
#define KIN_FIXED_MAX_ARM_MM 512
#define KIN_FIXED_TOLERANCE_Q5 ((int32_t)(KIN_FIXED_TOLERANCE_MM * (1L << KIN_FIXED_LENGTH_BITS) + 0.5f))

struct kin_math_fixed {
  typedef int32_t Angle;
  typedef int32_t Length;
  enum { rounds_near_stretch = 1 };

  struct Model {
    int32_t link[3];
    int32_t lower[3], upper[3];
  };

  static int32_t turn() { return (int32_t)KIN_TRIG_TURN; }
  static int32_t reach_slack() { return 1; }  // 1/32 mm: a reach compared a rounding past another counts as on it
  static int32_t half_turn() { return (int32_t)KIN_TRIG_HALF; }
  static int32_t limit_slack() { return 146; }  // 0.05 deg: closed-form rounding at a limit (then clamped)
  static int32_t near_limit() { return 1456; }  // 0.5 deg: beyond a limit by rounding, not by geometry
  static int32_t pitch_slack() { return 291; }  // 0.1 deg: a requested pitch met within the closed form's rounding

  static float angle_to_degrees(int32_t angle) { return (float)angle * (1.0f / KIN_TRIG_UNITS_PER_DEGREE); }


  // a^2 + b^2, for |a|, |b| < 2^15 (or a sum below 2^32).
  KIN_NOINLINE static uint32_t squared_norm(int32_t a, int32_t b) { return (uint32_t)(a * a) + (uint32_t)(b * b); }

  // The root of a Q10 square (below 2^30) in Q5, rounded: 4 x the square is Q12, its root Q6.
  KIN_NOINLINE static int32_t root(uint32_t squared) { return (int32_t)((kin_trig_isqrt(squared * 4) + 1) / 2); }

  KIN_NOINLINE static int32_t distance(int32_t reach, int32_t height) { return root(squared_norm(reach, height)); }



  static int32_t scale_q15(int32_t length, int32_t unit_q15)
  {
    return kin_trig_shift15(length * unit_q15 + (1L << 14));
  }

  // The end of the chain's first `links` links (reach, height; Q20, a Q5 length times a Q15
  // sine, exact) and its Jacobian by the three joints: column k is (height, -reach) of the
  // chain from joint k on, per radian (paper eq. 41-46; 0 past `links`).
  KIN_NOINLINE static void chain(const Model *m, const int32_t joint[3], uint8_t links, int32_t position[2],
                                 int32_t jacobian[2][3])
  {
    int32_t absolute = joint[0] + joint[1] + joint[2];  // of link k, from the last one inward
    int32_t reach = 0, height = 0;
    for (int8_t k = 2; k >= 0; --k) {
      if (k < links) {
        int32_t sine, cosine;
        kin_trig_sincos_q15(absolute, &sine, &cosine);
        reach += m->link[k] * sine;
        height += m->link[k] * cosine;
      }
      absolute -= joint[k];
      jacobian[0][k] = height;
      jacobian[1][k] = -reach;
    }
    position[0] = reach;
    position[1] = height;
  }

  // Forward kinematics of the whole chain: the tip's reach and height (Q5).
  static void tip(const Model *m, const int32_t joint[3], int32_t position[2])
  {
    int32_t jacobian[2][3];
    chain(m, joint, 3, position, jacobian);
    for (uint8_t k = 0; k < 2; ++k) position[k] = kin_trig_shift15(position[k] + (1L << 14));
  }

  static int32_t magnitude(int32_t v) { return v < 0 ? -v : v; }

  // |v| < bound, for 0 < bound <= 2^30, in one unsigned comparison: v + bound - 1 lands in
  // [0, 2 bound - 2] exactly then, and wraps beyond it otherwise.
  static bool magnitude_below(int32_t v, uint32_t bound) { return (uint32_t)v + (bound - 1) < 2 * bound - 1; }

  // Into (-half, half] by whole turns.
  KIN_NOINLINE static int32_t wrap(int32_t a)
  {
    while (a > half_turn()) a -= turn();
    while (a <= -half_turn()) a += turn();
    return a;
  }

  KIN_NOINLINE static bool within_tolerance(const Model *, const int32_t error[2], uint8_t tolerances)
  {
    if (!magnitude_below(error[0], 4097) || !magnitude_below(error[1], 4097)) return false;
    int32_t squared = (int32_t)squared_norm(error[0], error[1]);
    return squared <= KIN_FIXED_TOLERANCE_Q5 * KIN_FIXED_TOLERANCE_Q5 * tolerances * tolerances;
  }

  // The table trigonometry rounds: a pose counts when the chain puts its tip on the target.
  static bool confirm(const Model *m, const int32_t joint[3], int32_t reach, int32_t height, int32_t tip_out[2])
  {
    int32_t position[2];
    tip(m, joint, position);
    const int32_t error[2] = {reach - position[0], height - position[1]};
    if (!within_tolerance(m, error, 1)) return false;
    tip_out[0] = position[0];
    tip_out[1] = position[1];
    return true;
  }

  static int32_t aim(int32_t reach, int32_t height) { return kin_trig_atan2(reach, height); }

  // The point `length` out along `angle` (from vertical): (reach, height).
  KIN_NOINLINE static void polar(int32_t length, int32_t angle, int32_t *reach, int32_t *height)
  {
    int32_t unit[2];  // sine, cosine
    kin_trig_sincos_q15(angle, &unit[0], &unit[1]);
    int32_t *const out[2] = {reach, height};
    for (uint8_t k = 0; k < 2; ++k) *out[k] = scale_q15(length, unit[k]);
  }

  static void wrist_offset(const Model *m, int32_t sum, int32_t *reach, int32_t *height)
  {
    polar(m->link[2], sum, reach, height);
  }

  // Half-angle form: with A = (l1 + l2)^2 - d^2 and B = d^2 - (l1 - l2)^2 the elbow is
  // 2 atan2(sqrt A, sqrt B). Exact integers, no division, and well conditioned at full
  // stretch and full fold, where acos of the cosine rule loses half its digits.
  // Positive elbow: shoulder = aim - offset; the other branch mirrors both signs.
  struct TwoLink {
    int32_t aim, offset, elbow;
  };

  static int32_t shoulder(const TwoLink *s, bool positive_elbow)
  {
    return positive_elbow ? s->aim - s->offset : s->aim + s->offset;
  }

  KIN_NOINLINE static bool two_link_lengths(int32_t l1, int32_t l2, int32_t reach, int32_t height, TwoLink *s)
  {
    s->aim = kin_trig_atan2(reach, height);
    if (!magnitude_below(reach, 32768UL) || !magnitude_below(height, 32768UL)) return false;
    int32_t distance_squared = (int32_t)squared_norm(reach, height);
    if (distance_squared < 0) return false;  // beyond 2^31: far out of reach
    // A wrist point a rounding step beyond full stretch (or full fold) counts as on it.
    const int32_t slack = 2;
    int32_t longest = l1 + l2, shortest = magnitude(l1 - l2);
    if (distance_squared > (longest + slack) * (longest + slack)) return false;
    if (shortest > slack && distance_squared < (shortest - slack) * (shortest - slack)) return false;
    int32_t to_stretch = longest * longest - distance_squared;
    int32_t to_fold = distance_squared - shortest * shortest;
    if (to_stretch < 0) to_stretch = 0;
    if (to_fold < 0) to_fold = 0;
    s->elbow = 2 * kin_trig_atan2((int32_t)kin_trig_isqrt((uint32_t)to_stretch),
                                  (int32_t)kin_trig_isqrt((uint32_t)to_fold));
    int32_t sine, cosine;
    kin_trig_sincos_q15(s->elbow, &sine, &cosine);
    s->offset = kin_trig_atan2(l2 * sine, l1 * 32768L + l2 * cosine);
    return true;
  }

  static bool two_link(const Model *m, int32_t reach, int32_t height, TwoLink *s)
  {
    return two_link_lengths(m->link[0], m->link[1], reach, height, s);
  }
};

// What both fixed-point solvers (the closed form, the Jacobian iteration) take from their
// float interface, in kin_solve_fixed.cpp: one reading of the inputs, one choice of base
// orientation, one report.
struct kin_fixed_input {
  const kin_math_fixed::Model *model;  // the geometry's chain, converted once and kept
  int32_t x, y, height;                // the target from the base axis and the shoulder axis (Q5),
                                       // in this order (kin_fixed_read fills them in a loop)
  uint32_t across_squared;             // x^2 + y^2 (Q10)
  int32_t pitch;                       // the requested pitch, else the default one (binary)
};

// One base orientation for a target: the base angle (binary, and in degrees), the signed
// planar reach (Q5) and the world direction of positive reach (Q15).
struct kin_fixed_orientation {
  int32_t base;
  float degrees;
  int32_t reach;
  int32_t toward_x, toward_y;
};

// The inputs checked (KIN_BAD_INPUT, KIN_BELOW_TABLE, KIN_TOO_FAR beyond the whole chain)
// and converted.
kin_status kin_fixed_read(const kin_geometry *g, const kin_target *target, const kin_pose *warm, kin_fixed_input *in);
// The orientations the base range allows, facing the target first, then leaning back; over
// the axis one, the warm base's. Returns how many (0: KIN_BASE_RANGE).
uint8_t kin_fixed_orient(const kin_geometry *g, const kin_fixed_input *in, const kin_pose *warm,
                         kin_fixed_orientation orientation[2]);
// The result of joints (binary) whose chain puts the tip at tip[] (reach, height; Q5) for
// the target at the orientation's reach and `height`: KIN_OK within KIN_ACCEPT_MM.
kin_status kin_fixed_report(const kin_geometry *g, const kin_fixed_orientation *o, const int32_t tip[2],
                            int32_t height, const int32_t joint[3], kin_result *result);
// Degrees (|value| < 2^17) to a binary angle; false for NaN, infinity and beyond.
bool kin_fixed_angle(float degrees, int32_t *out);
// A binary angle within half a turn to degrees.
float kin_fixed_degrees(int32_t angle);

#endif
