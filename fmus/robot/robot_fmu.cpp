// The virtual robot FMU: the multi-body ZMP of the Dany walker from the servos' actual joint
// angles (issue 4, docs/robot.md). The input set before the step ending at t + h is the sample
// at t + h; every output is a function of the samples so far (the accelerations are backward
// differences of the link positions), so no output depends directly on an input, and the values
// after initialisation are those of the initial posture at rest.
#include "dany/default_robot.hpp"
#include "dany/fmu/model.hpp"
#include "dany/kinematics.hpp"
#include "dany/virtual_robot.hpp"
#include "robot_parameters.hpp"

#include <array>
#include <stdexcept>
#include <string>

namespace {

using namespace dany::fmu;
namespace k = dany::kinematics;
namespace r = dany::robot;

constexpr k::Leg kLegs[] = {k::Leg::Left, k::Leg::Right};
constexpr const char* kAxes[] = {"x", "y", "z"};

int index(k::Leg leg) { return static_cast<int>(leg); }

// The foot frame origins of the straight default legs, the gait targets' start values.
r::Inputs default_inputs() {
  r::Inputs in;
  const k::RobotModel robot = k::default_robot();
  for (k::Leg leg : kLegs) in.target[index(leg)] = k::foot_to_waist(robot, leg, k::JointVector::Zero()).topRightCorner<3, 1>();
  return in;
}

class RobotModelFmu : public Model {
 public:
  void declare(VariableTable& t) override {
    for (k::Leg leg : kLegs) {
      const std::string p = std::string(k::leg_name(leg)) + ".";
      for (int j = 0; j < k::kJoints; ++j) {
        t.input("pos." + p + k::joint_name(j), in_.q[index(leg)](j)).unit("rad")
            .description(std::string("actual ") + k::joint_name(j) + " angle (from servo.pos.*)");
      }
    }
    t.input("support_leg", in_.support_leg)
        .description("the support leg, 1 left or 2 right (from gait.support_leg): its foot stays fixed in the world");
    t.input("phase", in_.phase)
        .description("0 double support (both soles carry), 1 left support, 2 right support (from gait.phase)");
    for (k::Leg leg : kLegs) {
      for (int a = 0; a < 3; ++a) {
        t.input(std::string("target.") + k::leg_name(leg) + "." + kAxes[a], in_.target[index(leg)](a)).unit("m")
            .description(std::string("gait foot target, ") + kAxes[a] +
                         " in the gait's planned waist frame (from gait.target.*; only for zmp_ctrl)");
      }
    }

    t.parameter("g", params_.g).unit("m/s2").description("gravitational acceleration");
    t.parameter("acceleration_filter", params_.acceleration_filter).unit("s")
        .description("time constant of a first-order low-pass on the link accelerations (0: off, the raw differences)");
    t.parameter("sensor_noise", params_.sensor_noise).unit("N")
        .description("standard deviation of the Gaussian noise on each foot sensor reading (0: exact)");
    t.parameter("sensor_seed", sensor_seed_).description("seed of the sensor noise");
    declare_robot_parameters(t, robot_);

    const auto out = [&](const std::string& name, auto& field, const char* unit, const std::string& what) {
      VariableRef v = t.output(name, field);
      v.depends_on({}).description(what);
      if (*unit) v.unit(unit);
    };
    out("zmp.x", zmp_[0], "m", "multi-body ZMP, x in the world frame");
    out("zmp.y", zmp_[1], "m", "multi-body ZMP, y in the world frame");
    out("zmp_ctrl.x", zmp_ctrl_[0], "m", "the ZMP in the gait's planned waist frame (the frame of gait.zmp_ref), x");
    out("zmp_ctrl.y", zmp_ctrl_[1], "m", "the ZMP in the gait's planned waist frame (the frame of gait.zmp_ref), y");
    out("support.x_min", bounds_[0], "m", "support polygon bounds (supporting sole, or both in double support), world");
    out("support.x_max", bounds_[1], "m", "support polygon bounds (supporting sole, or both in double support), world");
    out("support.y_min", bounds_[2], "m", "support polygon bounds (supporting sole, or both in double support), world");
    out("support.y_max", bounds_[3], "m", "support polygon bounds (supporting sole, or both in double support), world");
    out("zmp_inside", inside_, "", "the ZMP is inside the support polygon (or on its edge)");
    out("zmp_margin", margin_, "m", "signed distance from the ZMP to the support polygon's nearest edge, > 0 inside");
    out("force.z", force_, "N", "vertical ground reaction force, sum of m_i (z''_i + g)");
    out("lift_off", lift_off_, "", "force.z <= 0: no contact force (the ZMP is then the CoM's ground projection)");
    for (k::Leg leg : kLegs) {
      for (int c = 0; c < r::kCorners; ++c) {
        out(std::string("sensor.") + k::leg_name(leg) + "." + r::corner_name(c), sensors_[index(leg)][c], "N",
            std::string("force sensor at the ") + r::corner_name(c) + " corner of the " + k::leg_name(leg) + " sole");
      }
    }
    out("landing.angle", landing_angle_, "rad",
        "rotation that put the current support sole flat on the ground at its touch-down (0: it landed flat)");
    out("landing.height", landing_height_, "m",
        "height of the current support sole above the ground at its touch-down, removed by that re-levelling");
    for (int a = 0; a < 3; ++a) {
      out(std::string("com.") + kAxes[a], com_(a), "m", std::string("whole-robot centre of mass, ") + kAxes[a] + " in the world frame");
    }
    for (int a = 0; a < 3; ++a) {
      out(std::string("waist.") + kAxes[a], waist_(a), "m", std::string("waist frame origin, ") + kAxes[a] + " in the world frame");
    }
    for (k::Leg leg : kLegs) {
      for (int a = 0; a < 3; ++a) {
        out(std::string("foot.") + k::leg_name(leg) + "." + kAxes[a], feet_[index(leg)](a), "m",
            std::string(k::leg_name(leg)) + " foot frame origin (on the sole), " + kAxes[a] + " in the world frame");
      }
    }
    t.default_experiment({0, 1, 1e-3, 0});
  }

  Status initialize(Logger& log) override {
    bool ok = validate_robot_parameters(robot_, log);
    if (const std::string e = r::parameter_errors(robot_, parameters()); !e.empty()) {
      log.error(e);
      ok = false;
    }
    if (const std::string e = r::input_error(in_); !e.empty()) {
      log.error(e);
      ok = false;
    }
    if (!ok) return Status::Error;
    robot_model_ = r::VirtualRobot(robot_, parameters());
    robot_model_.start(in_);
    initialized_ = true;
    return publish(robot_model_, "at initialisation", log);
  }

  void evaluate() override {
    if (initialized_) return;  // the outputs change only at steps
    // Before initialisation the outputs preview the first sample: the current inputs, at rest.
    if (!r::input_error(in_).empty() || !r::parameter_errors(robot_, parameters()).empty() ||
        !(k::total_mass(robot_) > 0)) {
      return;
    }
    r::VirtualRobot preview(robot_, parameters());
    preview.start(in_);
    copy_outputs(preview);
  }

  Status do_step(double t, double h, Logger& log) override {
    try {
      robot_model_.step(in_, h);
    } catch (const std::invalid_argument& e) {
      log.error(cat("step from t = ", t, " s: ", e.what()));
      return Status::Error;
    }
    return publish(robot_model_, cat("at t = ", t + h, " s"), log);
  }

 private:
  r::Parameters parameters() const {
    r::Parameters p = params_;
    p.sensor_seed = sensor_seed_;
    return p;
  }

  void copy_outputs(const r::VirtualRobot& model) {
    const r::Outputs& o = model.outputs();
    zmp_[0] = o.zmp.x();
    zmp_[1] = o.zmp.y();
    zmp_ctrl_[0] = o.zmp_ctrl.x();
    zmp_ctrl_[1] = o.zmp_ctrl.y();
    bounds_[0] = o.x_min;
    bounds_[1] = o.x_max;
    bounds_[2] = o.y_min;
    bounds_[3] = o.y_max;
    inside_ = o.zmp_inside;
    margin_ = o.zmp_margin;
    force_ = o.force_z;
    lift_off_ = o.lift_off;
    landing_angle_ = o.landing_angle;
    landing_height_ = o.landing_height;
    sensors_ = model.noisy_sensors();
    com_ = o.com;
    waist_ = o.waist;
    feet_ = o.foot;
  }

  // The first lift-off is logged as a warning (once).
  Status publish(const r::VirtualRobot& model, const std::string& when, Logger& log) {
    copy_outputs(model);
    if (!lift_off_ || lift_off_logged_) return Status::OK;
    lift_off_logged_ = true;
    log.warning(cat("lift-off ", when, ": force.z = ", force_, " N <= 0, the accelerations lift the robot off the",
                    " ground; the ZMP is reported as the CoM's ground projection and the sensors read 0 N",
                    " (lift_off = true; further lift-offs are not logged)"));
    return Status::Warning;
  }

  k::RobotModel robot_ = k::default_robot();
  r::Parameters params_;
  int sensor_seed_ = 0;
  r::Inputs in_ = default_inputs();
  r::VirtualRobot robot_model_;
  bool initialized_ = false, lift_off_logged_ = false;

  double zmp_[2] = {0, 0}, zmp_ctrl_[2] = {0, 0}, bounds_[4] = {0, 0, 0, 0};
  bool inside_ = false, lift_off_ = false;
  double margin_ = 0, force_ = 0, landing_angle_ = 0, landing_height_ = 0;
  std::array<r::SoleReadings, 2> sensors_{};
  k::Vec3 com_ = k::Vec3::Zero(), waist_ = k::Vec3::Zero();
  std::array<k::Vec3, 2> feet_{k::Vec3::Zero(), k::Vec3::Zero()};
};

}  // namespace

DANY_FMU(RobotModelFmu, "robot", "Virtual robot: multi-body ZMP, support polygon and foot force sensors of the Dany walker")
