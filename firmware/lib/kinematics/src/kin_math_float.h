// Float number policy for kin_planar: angles in radians, lengths in millimetres, avr-libc's
// libm. The closed form is exact up to float rounding, so a pose needs no forward
// kinematics to confirm it. Internal header: included by the solver sources only.
#ifndef HUEPICK_KIN_MATH_FLOAT_H
#define HUEPICK_KIN_MATH_FLOAT_H

#include <math.h>

#include "kinematics.h"
#include "kin_internal.h"

#ifndef KIN_LIMIT_SLACK_RAD
#define KIN_LIMIT_SLACK_RAD 5e-5f   // rounding of a closed-form joint on its limit (then clamped)
#endif

struct kin_math_float {
  typedef float Angle;
  typedef float Length;

  struct Model {
    float link[3];
    float lower[3], upper[3];
  };

  enum { rounds_near_stretch = 0 };  // a float wrist point is off by far less than the limit slack

  static float turn() { return 2 * KIN_PI; }
  static float reach_slack() { return 1e-3f; }  // mm: a reach compared a rounding past another counts as on it
  static float half_turn() { return KIN_PI; }
  static float limit_slack() { return KIN_LIMIT_SLACK_RAD; }
  // A pose this far past a limit, and the pitch slack of its redo: for formats that round
  // near full stretch (rounds_near_stretch), so never here.
  static float near_limit() { return 0; }
  static float pitch_slack() { return 0; }

  static float distance(float reach, float height) { return kin_hypot(reach, height); }
  static float wrap(float a) { return kin_wrap(a, KIN_PI); }
  static float magnitude(float v) { return fabsf(v); }
  static float aim(float reach, float height) { return atan2f(reach, height); }

  // The point `length` out along `angle` (from vertical): (reach, height).
  KIN_NOINLINE static void polar(float length, float angle, float *reach, float *height)
  {
    float sine, cosine;
    kin_sincos(angle, &sine, &cosine);
    *reach = length * sine;
    *height = length * cosine;
  }

  static void wrist_offset(const Model *m, float sum, float *reach, float *height)
  {
    polar(m->link[2], sum, reach, height);
  }

  // Forward kinematics of the chain: the tip's reach and height.
  KIN_NOINLINE static void tip(const Model *m, const float joint[3], float position[2])
  {
    float tails[2][3];
    kin_chain_tails(m->link, joint, 1.0f, tails);
    position[0] = tails[0][0];
    position[1] = tails[1][0];
  }

  // A closed-form pose's tip is the target, up to float rounding: nothing to confirm.
  static bool confirm(const Model *, const float *, float reach, float height, float tip[2])
  {
    tip[0] = reach;
    tip[1] = height;
    return true;
  }

  // 2-link (l1, l2) to (reach, height), with A = (l1 + l2)^2 - d^2 and B = d^2 - (l1 - l2)^2:
  // the elbow is atan2(2 sqrt(AB), B - A) and the first link sits atan2(sqrt(AB),
  // l1^2 + d^2 - l2^2) off the aim; both well conditioned at full stretch and full fold.
  // The shoulder, aim -+ offset, is one atan2 of the two directions' complex product,
  // taken only for a branch that is tried.
  struct TwoLink {
    float reach, height, area, cosine;  // the aim's direction and the offset's (unnormalised)
    float elbow;
  };

  KIN_NOINLINE static float shoulder(const TwoLink *s, bool positive_elbow)
  {
    const float area = positive_elbow ? s->area : -s->area;
    return atan2f(s->reach * s->cosine - s->height * area, s->height * s->cosine + s->reach * area);
  }

  KIN_NOINLINE static bool two_link_lengths(float l1, float l2, float reach, float height, TwoLink *s)
  {
    const float d2 = reach * reach + height * height, longest = l1 + l2, shortest = l1 - l2;
    const float slack = 1e-5f * longest * longest;  // rounding a hair beyond reach
    const float to_stretch = longest * longest - d2, to_fold = d2 - shortest * shortest;
    if (to_stretch < -slack || to_fold < -slack) return false;
    // A + B = 4 l1 l2 > 0: at most one is negative (a rounding), and then the root is 0.
    const float product = to_stretch * to_fold, area = product > 0 ? sqrtf(product) : 0;
    s->reach = reach;
    s->height = height;
    s->area = area;
    s->cosine = l1 * l1 + d2 - l2 * l2;
    s->elbow = atan2f(2 * area, to_fold - to_stretch);
    return true;
  }

  static bool two_link(const Model *m, float reach, float height, TwoLink *s)
  {
    return two_link_lengths(m->link[0], m->link[1], reach, height, s);
  }
};

#endif
