// Walking pattern generator of the Dany walker: the walking sequence that fed the thesis's
// kinematics simulator (section 4.2.1.3, Fig. 4.9), as foot trajectories in the waist frame turned
// into joint commands by the kinematics core's analytic inverse kinematics. Pure C++17 + Eigen:
// no FMI, no I/O. docs/gait.md gives every formula and convention.
//
// In short: the waist stays upright at hip_height above the ground and moves forward with smooth
// velocity ramps; the support foot stays flat and still on the ground; the swing foot follows a
// quintic profile in x and a C2 bump in z, so its velocity is continuous (zero over the ground) at
// lift-off and touch-down. The first step swings the right foot (the left supports); every step
// lands step_length ahead of the other foot, except the last, which brings the feet side by side.
// Only the six pitch joints walk (hip_roll = ankle_roll = 0); the four roll joints belong to the
// balance input M.
#pragma once

#include "dany/kinematics.hpp"

#include <Eigen/Core>

#include <array>
#include <string>
#include <vector>

namespace dany::gait {

namespace kin = dany::kinematics;
using kin::JointVector;
using kin::Leg;
using kin::Vec3;
using Vec2 = Eigen::Vector2d;

struct GaitParameters {
  double step_length = 0.04;          // m: how far ahead of the support foot the swing foot lands
  double step_height = 0.02;          // m: apex of the swing sole above the ground
  double step_period = 1.0;           // s: one step = double support, then single support
  double double_support_ratio = 0.2;  // share of each step spent in double support, in (0, 1)
  int steps = 10;                     // number of steps, >= 1, the last one closing the feet
  double hip_height = 0.33;           // m: height of the waist-frame origin above the ground
  double start_delay = 0.5;           // s: standing still before the first step
  double balance_ramp_time = 0;       // s: the balance input's ramp (balance_ramp.hpp), >= 0; 0: at once
};

// The FMU's Integer codes.
enum class Phase : int { DoubleSupport = 0, LeftSupport = 1, RightSupport = 2 };

// One instant of the nominal gait (balance input M = 0).
struct GaitState {
  Phase phase = Phase::DoubleSupport;
  // The leg the gait stands on; in double support the one that landed last (before the first
  // step: the left leg, the first support leg).
  Leg support_leg = Leg::Left;
  int step_index = 0;  // the step in progress (0-based); 0 before the walk, `steps` after it
  bool done = false;   // the walk is over and the robot stands still
  // Foot targets (foot-frame origins, on the sole), waist frame; the soles are parallel to the
  // ground. Indexed by Leg. These are the pre-balance targets (balance input M = 0).
  std::array<Vec3, 2> foot{Vec3::Zero(), Vec3::Zero()};
  // Centre of the current support polygon (x, y) in the planned waist frame: G moved by (waist_x,
  // waist_y), the waist frame of the unswayed robot (waist_y = 0) but in the preview mode.
  Vec2 zmp_ref = Vec2::Zero();
  double waist_x = 0;  // m: forward travel of the waist over the ground since the start
  double waist_y = 0;  // m: lateral position of the waist over the ground (0 but in the preview mode)
};

// The nominal gait as a function of time. Construct it only from parameters that passed
// check_parameters() (or at least its range checks): it does no checking itself.
class Gait {
 public:
  Gait() : Gait(kin::RobotModel{}, GaitParameters{}) {}
  Gait(const kin::RobotModel& robot, const GaitParameters& params);

  // t: time since the start of the simulation [s].
  GaitState at(double t) const;

  const GaitParameters& parameters() const { return p_; }
  double walk_start() const { return p_.start_delay; }  // the first step's double support begins
  double walk_end() const { return t_done_; }           // `done` from here on
  // Where the steps begin: t_step(k) = walk_start() + k * step_period (k = 0 .. steps).
  double step_start(int k) const { return p_.start_delay + k * p_.step_period; }

 private:
  double waist_x(double t) const;
  double landing_x(int k) const;  // where the swing foot of step k lands, ground frame [m]
  // Sole centre (support-polygon centre of one foot) in the ground frame, for a foot at world x.
  Vec2 sole_centre(Leg leg, double x) const;

  GaitParameters p_;
  std::array<double, 2> hip_y_{0, 0};  // foot y (under each hip) [m], by Leg
  double sole_dx_ = 0;                 // sole centre ahead of the foot-frame origin [m]
  double t_ds_ = 0, t_ss_ = 0;         // phase durations [s]
  double ramp_ = 0;                    // waist velocity ramps [s]
  double speed_ = 0;                   // mean waist speed [m/s]
  double t_ramp_down_ = 0, t_done_ = 0;
};

// A parameter that cannot be used, and why (the message names the parameter, its value and the
// limit, e.g. "infeasible parameter step_length = 0.3 m: ...; the largest feasible ... is 0.18 m").
struct Problem {
  std::string parameter;
  std::string message;
};

// Every range problem (finite values, signs, 0 < double_support_ratio < 1, steps >= 1); when the
// ranges are fine, whether the inverse kinematics reaches every target of the walk (sampled in
// every phase of every distinct step) within the joint limits. An IK failure is blamed on
// hip_height (the robot cannot even stand), step_height (it cannot step in place) or step_length,
// in that order, with the feasible limit found by bisection. Empty: feasible.
std::vector<Problem> check_parameters(const kin::RobotModel& robot, const GaitParameters& params);

struct JointCommands {
  std::array<JointVector, 2> q{JointVector::Zero(), JointVector::Zero()};  // by Leg [rad]
  std::array<Vec3, 2> foot{Vec3::Zero(), Vec3::Zero()};                    // targets, waist frame [m]
};

// Joint angles of both legs for the state's foot targets (soles parallel to the ground), from
// the kinematics core's analytic IK. out.q on entry, where finite, is the previous command: it
// seeds the IK, which returns the solution branch nearest it. On failure returns false, q is NaN
// and *why (if given) says which foot, where and why.
bool solve(const kin::RobotModel& robot, const GaitState& state, JointCommands& out, std::string* why = nullptr);

// The balance input M [rad] on top of nominal commands: hip_roll += M and ankle_roll += M on both
// legs. With the project's DH conventions z5 points opposite to z1 at the sole-flat pose, so +M on
// ankle_roll (not -M) keeps each sole parallel to the ground: R_F = Rx(q1 + M) Ry(-phi)
// Rx(-(q5 + M)) = I at phi = 0. Each foot target turns by Rx(M) about its leg's hip-roll axis, so
// the returned targets are still what forward kinematics of the returned angles reaches. With
// both feet on the ground, +M moves the feet towards +y in the waist frame: the torso sways to the
// right (-y) over the feet. check_parameters() verifies this by forward kinematics for the robot
// at hand and reports a robot whose DH table breaks it.
JointCommands with_balance(const kin::RobotModel& robot, const JointCommands& nominal, double balance_m);

// The sign of M on ankle_roll that keeps the sole flat: +1 when alpha1 and alpha4 have the same
// sign (z5 opposite to z1, as in robots/dany.toml), -1 when they differ.
double ankle_roll_balance_sign(const kin::LegModel& leg);

}  // namespace dany::gait
