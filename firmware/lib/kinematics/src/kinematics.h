// HuePick kinematics: world target -> base angle + planar 3-link chain angles.
//
// Conventions (README "Conventions"):
//  - World frame: the table plane z = 0 as the camera calibration defines it,
//    right-handed, z up, millimetres.
//  - Base angle: 0 when the arm faces arm_yaw (deg, counter-clockwise from world +x),
//    growing counter-clockwise seen from above.
//  - Planar chain (paper eq. 26-27): joint angles from vertical, positive toward the
//    reach direction; reach = horizontal distance from the base axis, height = above
//    the shoulder axis (world z = base_h + height).
//  - Pitch: the gripper's angle below horizontal, pitch = j1 + j2 + j3 - 90 deg;
//    90 = pointing straight down, 0 = horizontal forward.
//
// Portable: <stdint.h> and <math.h> only, no heap; compiles natively and for the ATmega328P.
#ifndef HUEPICK_KINEMATICS_H
#define HUEPICK_KINEMATICS_H

#include <stddef.h>
#include <stdint.h>

#define KIN_JOINTS 3  // shoulder, elbow, wrist

typedef struct {
  float L1, L2, L3;                  // shoulder-elbow, elbow-wrist, wrist-gripper tip (mm)
  float base_h;                      // shoulder axis above the table (mm)
  float arm_x, arm_y;                // world position of the base axis (mm)
  float arm_yaw;                     // world direction the base faces at base angle 0 (deg)
  float base_min, base_max;          // base servo range (deg)
  float joint_min[KIN_JOINTS];       // deg
  float joint_max[KIN_JOINTS];       // deg
  float default_pitch;               // preferred pitch when a target asks for none (deg)
} kin_geometry;

// Default geometry for tests and examples: L1 105, L2 98, L3 150, base_h 70 mm,
// base at the world origin facing +x, every joint and the base in [-90, 90], pitch 90.
void kin_default_geometry(kin_geometry *geometry);

// Status codes; kin_status_name() gives the snake_case word used on the wire.
typedef enum {
  KIN_OK = 0,
  KIN_TOO_FAR,         // outside the workspace: farther than the chain reaches
  KIN_TOO_CLOSE,       // inside the inner hole of the workspace
  KIN_BELOW_TABLE,     // target z < 0
  KIN_BASE_RANGE,      // the base servo cannot turn that way
  KIN_JOINT_LIMITS,    // geometrically reachable, but not within the joint limits
  KIN_NOT_CONVERGED,   // iteration cap hit above the tolerance
  KIN_BAD_INPUT        // NaN, infinity, or an absurd value
} kin_status;

const char *kin_status_name(kin_status status);

typedef struct {
  float x, y, z;       // world target of the gripper tip (mm)
  float pitch;         // requested pitch (deg), used when has_pitch
  uint8_t has_pitch;
} kin_target;

typedef struct {
  float base;                  // deg
  float joint[KIN_JOINTS];     // deg: shoulder, elbow, wrist
} kin_pose;

typedef struct {
  kin_status status;
  kin_pose pose;               // the solution (meaningful only when status == KIN_OK)
  float pitch;                 // achieved pitch (deg)
  float x, y, z;               // achieved world position of the tip (mm)
  float residual;              // distance achieved-target (mm)
  uint8_t iterations;          // iterations of an iterative solver, all starts included (0: closed form)
} kin_result;

// Planar forward kinematics, paper eq. 26-27: reach and height of the tip from the shoulder axis.
void kin_planar_fk(const kin_geometry *geometry, const float joint[KIN_JOINTS],
                   float *reach, float *height);

// World forward kinematics of a whole pose (base included).
void kin_world_fk(const kin_geometry *geometry, const kin_pose *pose,
                  float *x, float *y, float *z);

// Jacobian of (reach, height) by the three joint angles, paper eq. 41-46, per radian.
void kin_planar_jacobian(const kin_geometry *geometry, const float joint[KIN_JOINTS],
                         float jacobian[2][KIN_JOINTS]);

// Base angle and horizontal reach for a world (x, y), with atan2 and the yaw offset.
kin_status kin_base_angle(const kin_geometry *geometry, float x, float y,
                          float *base_deg, float *reach);

// Inverse kinematics. `warm` is the current pose to start from, or NULL for a cold start.
// Returns result->status; anything but KIN_OK means the target must not be moved to.
kin_status kin_solve(const kin_geometry *geometry, const kin_target *target,
                     const kin_pose *warm, kin_result *result);
// The same closed form in fixed point (interface in float; the arithmetic in integers).
kin_status kin_solve_fixed(const kin_geometry *geometry, const kin_target *target,
                           const kin_pose *warm, kin_result *result);

// The two point-to-point solvers. Both refuse an unreachable target with the same status
// codes and never return a pose outside the joint limits. The closed form of a build is
// kin_solve, or kin_solve_fixed in one built with KIN_FIXED=1 (tools/build-firmware --ik
// fixed); kin_line_step leans on the same one for its reasons.
typedef enum {
  KIN_SOLVER_CLOSED = 0,    // the build's closed form: exact, no iteration
  KIN_SOLVER_JACOBIAN = 1   // the paper's Jacobian pseudo-inverse iteration, seeded from `warm`
} kin_solver;

// Point-to-point IK by `solver`. `warm` is the current pose (NULL: a cold start); the
// Jacobian iteration starts from it, the closed form takes only its elbow side from it.
// Without a requested pitch the closed form takes default_pitch (or the reachable pitch
// nearest it), the Jacobian iteration the position alone, as the paper does: its pitch
// moves as little as the position lets it.
kin_status kin_solve_with(kin_solver solver, const kin_geometry *geometry, const kin_target *target,
                          const kin_pose *warm, kin_result *result);

// A point move from where the arm is, `now` (never NULL: KIN_BAD_INPUT): kin_solve_with's
// pose alone, without the tip, pitch and residual a point solve reports, so that a
// firmware that needs only the pose links no cold starts and no forward kinematics of the
// result (kin_tip_of gives them). On a failure *pose is left as it is.
kin_status kin_move_from(kin_solver solver, const kin_geometry *geometry, const kin_target *target,
                         const kin_pose *now, kin_pose *pose);

// Where the gripper tip is: world mm, and the pitch (deg, within [-180, 180)).
typedef struct {
  float x, y, z, pitch;
} kin_tip;
// A tip's x, y, z and pitch, and a target's, are read and written as arrays of floats in
// that order (the line follower, the pick's points, the solvers' copies between the two).
static_assert(offsetof(kin_tip, y) == sizeof(float) && offsetof(kin_tip, z) == 2 * sizeof(float) &&
                  offsetof(kin_tip, pitch) == 3 * sizeof(float) && sizeof(kin_tip) == 4 * sizeof(float),
              "kin_tip: four consecutive floats");
static_assert(offsetof(kin_target, y) == sizeof(float) && offsetof(kin_target, z) == 2 * sizeof(float) &&
                  offsetof(kin_target, pitch) == 3 * sizeof(float),
              "kin_target: x, y, z, pitch as a tip's");

// Forward kinematics of a whole pose, with its pitch.
void kin_tip_of(const kin_geometry *geometry, const kin_pose *pose, kin_tip *tip);

// An angle (deg, or any unit with `half` its half turn) moved by whole turns into (-half, half].
float kin_wrap(float angle, float half);

#ifndef KIN_LINE_TOLERANCE_MM
#define KIN_LINE_TOLERANCE_MM 0.002f  // a line step ends at most this far from its point
#endif

// One step of straight-line Cartesian motion: from `now` onto `point` (x, y, z mm, pitch
// deg), the line's next point a few mm on (the caller paces the line and hands every step
// its point; the last step's point is the goal). The base turns to face the point (atan2),
// facing it or leaning back, whichever turns it less; the wrist point its pitch fixes is
// reached by damped Newton steps through the pseudo-inverse of the wrist point's 2x2
// Jacobian by shoulder and elbow, the wrist taking the rest of the joint sum. KIN_OK with
// *next within KIN_LINE_TOLERANCE_MM of the point; else *next == *now and the reason:
// the closed form's when the point is out of reach (KIN_TOO_FAR, KIN_BELOW_TABLE ...),
// KIN_JOINT_LIMITS for a point the wrist meets only past its limit (an iterate on the way
// may cross a limit: it is clamped and held, only the end is judged), KIN_BASE_RANGE for
// a base that would turn more than 20 deg, KIN_NOT_CONVERGED. Never a jump: the elbow keeps
// its side. `next` may be `now`.
kin_status kin_line_step(const kin_geometry *geometry, const kin_pose *now, const kin_tip *point, kin_pose *next);

// Damped least squares alone, as in the paper but damped, step-clamped and limited: from
// `start` (NULL: the straight arm), pitch left free, no seeding, at most max_iterations.
// It aims at the target itself however near the base axis; only exactly on the axis is the
// base kept (there the straight arm, singular, does not move). For comparison and
// diagnostics; kin_solve is the one to move by.
kin_status kin_solve_dls(const kin_geometry *geometry, const kin_target *target,
                         const kin_pose *start, uint8_t max_iterations, kin_result *result);

#endif
