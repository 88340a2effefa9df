// Sagittal inverted pendulum of the support leg (thesis section 4.3.1, eq. 3.23-3.25): a point
// mass m at the hip on a massless leg pivoting at the support ankle. Pure C++17: no FMI, no I/O.
//
// Conventions (docs/pendulum.md derives and justifies them):
//   input: the ankle-to-hip vector (x forward, z up, in the waist frame) [m], taken as vertical
//          because the support sole is flat on the ground;
//   theta = atan2(x, z) in (-pi, pi]: the leg's angle from the vertical, > 0 when the hip is ahead
//          of the ankle; L = |(x, z)|; v = L * theta_dot, the hip's speed across the leg;
//   tau:   the ankle torque on the leg, > 0 when it pushes the hip backward (against theta > 0),
//          which moves the centre of pressure forward: tau = x_cop * F_z;
//   edges: the sole reaches x_toe ahead of and x_heel behind the ankle (both >= 0).
#pragma once

#include <array>

#include "dany/backward_difference.hpp"

#include <string>
#include <vector>

namespace dany::pendulum {

struct Parameters {
  double m = 0;      // mass at the hip [kg]
  double g = 9.81;   // gravity [m/s^2]
  double x_toe = 0;  // sole reach ahead of the ankle [m]
  double x_heel = 0; // sole reach behind the ankle [m]
  double acceleration_filter = 0;  // time constant of a first-order low-pass on theta_ddot, 0: off [s]
};

// One message per infeasible parameter, naming it and its limit; empty if all are feasible.
std::vector<std::string> parameter_errors(const Parameters& p);

// L - x sin(theta) below this is singular (the hip within the sole's reach of the ankle) [m].
constexpr double kMinDenominator = 1e-6;

// The ankle torque that puts the centre of pressure at x (+x_toe or -x_heel), eq. 3.23 solved for
// tau: m x cos(theta) (g L cos(theta) - v^2) / (L - x sin(theta)). Singular (L - x sin(theta) <
// kMinDenominator): tau = 0 and singular = true.
struct EdgeTorque {
  double tau = 0;  // [N.m]
  bool singular = false;
};
EdgeTorque edge_torque(const Parameters& p, double theta, double L, double v, double x);
// Eq. 3.24/3.25: the same without the centripetal term, m g x cos^2(theta) L / (L - x sin(theta)).
EdgeTorque edge_torque_static(const Parameters& p, double theta, double L, double x);

// The pendulum's kinematic state at one sample.
struct Motion {
  double theta = 0, L = 0;           // [rad], [m]
  double theta_dot = 0, L_dot = 0;   // [rad/s], [m/s]
  double theta_ddot = 0;             // [rad/s^2]
};

struct Outputs {
  Motion motion;
  double v = 0;                                      // L * theta_dot [m/s]
  double tau_toe_max = 0, tau_heel_min = 0;          // eq. 3.23 [N.m]
  double tau_toe_max_approx = 0, tau_heel_min_approx = 0;  // eq. 3.24/3.25 [N.m]
  double tau_required = 0;  // m g L sin(theta) - m L^2 theta_ddot - 2 m L L_dot theta_dot [N.m]
  double margin = 0;        // min(tau_toe_max - tau_required, tau_required - tau_heel_min) [N.m]
  bool lift_off = false;    // v^2 >= g L cos(theta): no normal force left
  bool singular_toe = false, singular_heel = false;  // that edge torque is singular (see edge_torque)
  bool singular = false;    // either is
  bool tipping = false;     // margin < 0, lift_off or singular
};

// The outputs of one kinematic state.
Outputs evaluate(const Parameters& p, const Motion& motion);

// The pendulum fed with ankle-to-hip samples; the derivatives come from their backward
// differences (backward_difference.hpp) on the actual step sizes.
class SagittalPendulum {
 public:
  explicit SagittalPendulum(const Parameters& p = {}) : p_(p) {}

  // Start (or restart) from one sample, at rest.
  void reset(double x, double z);
  // A new sample, h > 0 after the previous one.
  void step(double x, double z, double h);

  const Outputs& outputs() const { return out_; }
  const Parameters& parameters() const { return p_; }

 private:
  void update();

  Parameters p_;
  BackwardDifferences<2> history_;  // (unwrapped theta, L)
  double theta_ = 0, length_ = 0;  // the newest sample
  double theta_unwrapped_ = 0;
  std::array<double, 1> theta_ddot_{};  // low-passed when acceleration_filter > 0
  Outputs out_;
};

}  // namespace dany::pendulum
