// The pendulum FMU: the sagittal inverted pendulum of the support leg (thesis 4.3.1). Inputs: the
// support ankle-to-hip vector (from kinematics.support.ankle_to_hip.*), the support leg (from
// gait.support_leg), and for double support the phase (gait.phase) and the other ankle's offset
// (kinematics.support.ankle_to_other_ankle.x). The input set for the step ending at t + h is the
// sample at t + h; the outputs are functions of the samples so far (no direct feedthrough),
// theta_dot and theta_ddot their backward differences, restarted when the support leg changes.
// docs/pendulum.md.
#include "dany/default_robot.hpp"
#include "dany/fmu/model.hpp"
#include "dany/kinematics.hpp"
#include "dany/pendulum.hpp"

#include <cmath>
#include <string>

namespace {

using namespace dany::fmu;
namespace p = dany::pendulum;
namespace k = dany::kinematics;

p::Parameters default_parameters() {
  const k::RobotModel robot = k::default_robot();
  p::Parameters d;
  d.m = k::total_mass(robot);
  d.x_toe = robot.foot.toe;
  d.x_heel = robot.foot.heel;
  return d;
}

// The straight default leg: the ankle-pitch axis below the hip centre.
double default_leg_height() { return -k::leg_points(k::default_robot(), k::Leg::Left, k::JointVector::Zero()).ankle.z(); }

class PendulumModel : public Model {
 public:
  void declare(VariableTable& t) override {
    t.input("ankle_to_hip.x", x_).unit("m").description("support ankle to hip centre, x (forward) in the waist frame");
    t.input("ankle_to_hip.z", z_).unit("m").description("support ankle to hip centre, z (up) in the waist frame");
    t.input("support_leg", support_leg_)
        .description("the support leg, 1 left or 2 right (from gait.support_leg): a change starts a new pendulum");
    t.input("phase", phase_)
        .description("0 double support (the limits span both soles), 1 left or 2 right support (the support sole's)");
    t.input("ankle_to_other_ankle.x", other_x_).unit("m")
        .description("the other ankle ahead of the support ankle, x (forward) in the waist frame; used in double support");
    t.parameter("m", param_.m).unit("kg").description("mass at the hip (default: the default robot's total mass)");
    t.parameter("g", param_.g).unit("m/s2").description("gravitational acceleration");
    t.parameter("x_toe", param_.x_toe).unit("m").description("sole reach ahead of the ankle (robot.foot.toe)");
    t.parameter("x_heel", param_.x_heel).unit("m").description("sole reach behind the ankle (robot.foot.heel)");
    t.parameter("acceleration_filter", param_.acceleration_filter).unit("s")
        .description("time constant of a first-order low-pass on theta_ddot (0: off)");

    const auto out = [&](const char* name, auto& field, const char* unit, const char* what) {
      t.output(name, field).unit(unit).depends_on({}).description(what);
    };
    out("theta", theta_, "rad", "leg angle from the vertical, > 0 with the hip ahead of the ankle");
    out("L", L_, "m", "leg length, ankle to hip");
    out("theta_dot", theta_dot_, "rad/s", "leg angular velocity (backward difference)");
    out("theta_ddot", theta_ddot_, "rad/s2", "leg angular acceleration (backward difference)");
    out("L_dot", L_dot_, "m/s", "rate of change of the leg length (backward difference)");
    out("v", v_, "m/s", "hip speed across the leg, L * theta_dot");
    out("edge_front", front_, "m", "the support's front edge ahead of the ankle: the sole's toe, in double support the leading one");
    out("edge_rear", rear_, "m", "the support's rear edge behind the ankle: the sole's heel, in double support the trailing one");
    out("tau_toe_max", toe_, "N.m", "eq. 3.23: ankle torque with the centre of pressure at the front edge");
    out("tau_heel_min", heel_, "N.m", "eq. 3.23: ankle torque with the centre of pressure at the rear edge");
    out("tau_toe_max_approx", toe_approx_, "N.m", "eq. 3.24: tau_toe_max without the centripetal term");
    out("tau_heel_min_approx", heel_approx_, "N.m", "eq. 3.25: tau_heel_min without the centripetal term");
    out("tau_required", tau_, "N.m", "ankle torque the motion requires (> 0 pushes the hip backward)");
    out("margin", margin_, "N.m", "min(tau_toe_max - tau_required, tau_required - tau_heel_min); < 0 outside");
    t.output("tipping", tipping_).depends_on({}).description("the foot cannot stay flat: margin < 0, lift_off or singular");
    t.output("lift_off", lift_off_).depends_on({}).description("v^2 >= g L cos(theta): no normal force on the sole");
    t.output("singular", singular_).depends_on({}).description("L - x sin(theta) < 1e-6 m at an edge: its limit is 0");
    t.default_experiment({0, 1, 1e-3, 0});
  }

  Status initialize(Logger& log) override {
    const auto errors = p::parameter_errors(param_);
    for (const std::string& e : errors) log.error(e);
    if (!errors.empty() || !check_support(log)) return Status::Error;
    pendulum_ = p::SagittalPendulum(param_);
    pendulum_.reset(x_, z_, support());
    last_support_leg_ = support_leg_;
    initialized_ = true;
    return report(nullptr, log);
  }

  void evaluate() override {
    if (initialized_) {
      publish(pendulum_.outputs());
      return;
    }
    // Before initialisation the outputs preview the first sample: the current input, at rest.
    p::SagittalPendulum preview(param_);
    preview.reset(x_, z_, support());
    publish(preview.outputs());
  }

  Status do_step(double t, double h, Logger& log) override {
    if (!check_support(log)) return Status::Error;
    if (support_leg_ == last_support_leg_) {
      pendulum_.step(x_, z_, h, support());
    } else {  // the pivot moved to the other ankle: its history says nothing about this pendulum
      pendulum_.reset(x_, z_, support());
      last_support_leg_ = support_leg_;
    }
    const double end = t + h;
    return report(&end, log);
  }

 private:
  bool check_support(Logger& log) const {
    bool ok = true;
    if (support_leg_ != 1 && support_leg_ != 2) {
      log.error(cat("support_leg = ", support_leg_, " is invalid: it must be 1 (left) or 2 (right)"));
      ok = false;
    }
    if (phase_ < 0 || phase_ > 2) {
      log.error(cat("phase = ", phase_, " is invalid: it must be 0 (double support), 1 (left) or 2 (right support)"));
      ok = false;
    }
    return ok;
  }

  p::Support support() const { return {phase_ == 0, other_x_}; }

  void publish(const p::Outputs& o) {
    theta_ = o.motion.theta;
    L_ = o.motion.L;
    theta_dot_ = o.motion.theta_dot;
    theta_ddot_ = o.motion.theta_ddot;
    L_dot_ = o.motion.L_dot;
    v_ = o.v;
    front_ = o.edges.front;
    rear_ = o.edges.rear;
    toe_ = o.tau_toe_max;
    heel_ = o.tau_heel_min;
    toe_approx_ = o.tau_toe_max_approx;
    heel_approx_ = o.tau_heel_min_approx;
    tau_ = o.tau_required;
    margin_ = o.margin;
    tipping_ = o.tipping;
    lift_off_ = o.lift_off;
    singular_ = o.singular;
  }

  // The first lift-off and the first singular sample are logged as warnings (once each). t: the
  // sample's time, null at initialisation.
  Status report(const double* t, Logger& log) {
    const p::Outputs& o = pendulum_.outputs();
    if (!(o.lift_off && !lift_off_logged_) && !(o.singular && !singular_logged_)) return Status::OK;
    const std::string when = t ? cat("at t = ", *t, " s") : std::string("at initialisation");
    Status s = Status::OK;
    if (o.lift_off && !lift_off_logged_) {
      lift_off_logged_ = true;
      log.warning(cat("lift-off ", when, ": v^2 = ", o.v * o.v, " m2/s2 >= g L cos(theta) = ",
                      param_.g * o.motion.L * std::cos(o.motion.theta),
                      " m2/s2, the sole has no normal force (tipping = true; further lift-offs are not logged)"));
      s = Status::Warning;
    }
    if (o.singular && !singular_logged_) {
      singular_logged_ = true;
      log.warning(cat("singular pendulum ", when, ": L = ", o.motion.L, " m, L - x sin(theta) < ",
                      p::kMinDenominator, " m at the ", o.singular_toe ? "toe" : "heel",
                      " (the hip is within the sole's reach of the ankle); that limit is reported as 0 and"
                      " tipping = true (further singular samples are not logged)"));
      s = Status::Warning;
    }
    return s;
  }

  double x_ = 0, z_ = default_leg_height();
  int support_leg_ = 1, last_support_leg_ = 1;
  int phase_ = 1;        // single support: the support sole's limits, as before double support was modelled
  double other_x_ = 0;
  p::Parameters param_ = default_parameters();
  p::SagittalPendulum pendulum_;
  bool initialized_ = false, lift_off_logged_ = false, singular_logged_ = false;

  double theta_ = 0, L_ = 0, theta_dot_ = 0, theta_ddot_ = 0, L_dot_ = 0, v_ = 0;
  double front_ = 0, rear_ = 0, toe_ = 0, heel_ = 0, toe_approx_ = 0, heel_approx_ = 0, tau_ = 0, margin_ = 0;
  bool tipping_ = false, lift_off_ = false, singular_ = false;
};

}  // namespace

DANY_FMU(PendulumModel, "pendulum", "Sagittal inverted pendulum of the support leg: ankle torque limits (thesis 4.3.1)")
