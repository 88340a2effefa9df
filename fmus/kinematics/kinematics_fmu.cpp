// The kinematics FMU: forward kinematics of both legs and the whole-robot centre of mass, as a
// pure feedthrough (no state): joint angles in, foot poses, joint points and the CoM out, plus the
// sagittal vector from the support leg's ankle to the hip centre and the other ankle's offset
// from it (for the pendulum FMU). The parameters are the robot description (robot_params.hpp),
// their start values the default robot.
#include "dany/default_robot.hpp"
#include "dany/fmu/model.hpp"
#include "dany/kinematics.hpp"
#include "robot_parameters.hpp"

#include <stdexcept>
#include <string>
#include <vector>

namespace {

using namespace dany::fmu;
namespace k = dany::kinematics;

constexpr k::Leg kLegs[] = {k::Leg::Left, k::Leg::Right};
constexpr const char* kAxes[] = {"x", "y", "z"};

struct LegOutputs {
  k::Vec3 foot = k::Vec3::Zero();
  k::Mat3 R = k::Mat3::Identity();
  k::Vec3 hip = k::Vec3::Zero(), knee = k::Vec3::Zero(), ankle = k::Vec3::Zero();
};

class KinematicsModel : public Model {
 public:
  void declare(VariableTable& t) override {
    std::vector<std::string> all_inputs;
    for (k::Leg leg : kLegs) {
      const std::string p = std::string(k::leg_name(leg)) + ".";
      std::vector<std::string> leg_inputs;
      for (int j = 0; j < k::kJoints; ++j) {
        leg_inputs.push_back(p + k::joint_name(j));
        t.input(leg_inputs.back(), q_[index(leg)](j)).unit("rad").description(std::string(k::joint_name(j)) + " joint angle");
      }
      all_inputs.insert(all_inputs.end(), leg_inputs.begin(), leg_inputs.end());

      LegOutputs& out = out_[index(leg)];
      for (int i = 0; i < 3; ++i) {
        t.output(p + "foot." + kAxes[i], out.foot(i)).unit("m").depends_on(leg_inputs)
            .description(std::string("foot frame origin, ") + kAxes[i] + " in the waist frame");
      }
      for (int r = 0; r < 3; ++r) {
        for (int c = 0; c < 3; ++c) {
          const std::string rc = std::to_string(r + 1) + "," + std::to_string(c + 1);
          t.output(p + "foot.R[" + rc + "]", out.R(r, c)).depends_on(leg_inputs)
              .description("foot orientation in the waist frame, row,column " + rc);
        }
      }
      const std::pair<const char*, k::Vec3*> points[] = {{"hip", &out.hip}, {"knee", &out.knee}, {"ankle", &out.ankle}};
      for (const auto& [name, point] : points) {
        for (int i = 0; i < 3; ++i) {
          t.output(p + name + "." + kAxes[i], (*point)(i)).unit("m").depends_on(leg_inputs)
              .description(std::string(name) + " joint point, " + kAxes[i] + " in the waist frame");
        }
      }
    }
    for (int i = 0; i < 3; ++i) {
      t.output(std::string("com.") + kAxes[i], com_(i)).unit("m").depends_on(all_inputs)
          .description(std::string("whole-robot centre of mass, ") + kAxes[i] + " in the waist frame");
    }
    t.input("support_leg", support_leg_).description("the support leg: 1 left, 2 right (from gait.support_leg)");
    // The ankle point (DH frame 3 origin) moves with the first three joints of its leg only.
    std::vector<std::string> support_inputs = {"support_leg"};
    for (k::Leg leg : kLegs) {
      for (int j = 0; j < 3; ++j) support_inputs.push_back(std::string(k::leg_name(leg)) + "." + k::joint_name(j));
    }
    t.output("support.ankle_to_hip.x", ankle_to_hip_x_).unit("m").depends_on(support_inputs)
        .description("from the support leg's ankle-pitch axis to the hip centre (waist origin), x in the waist frame");
    t.output("support.ankle_to_hip.z", ankle_to_hip_z_).unit("m").depends_on(support_inputs)
        .description("from the support leg's ankle-pitch axis to the hip centre (waist origin), z in the waist frame");
    t.output("support.ankle_to_other_ankle.x", ankle_to_other_x_).unit("m").depends_on(support_inputs)
        .description("from the support leg's ankle-pitch axis to the other leg's, x in the waist frame");
    declare_robot_parameters(t, robot_);
    t.default_experiment({0, 1, 0.01, 0});
  }

  Status initialize(Logger& log) override {
    const bool robot_ok = validate_robot_parameters(robot_, log);
    const bool support_ok = check_support_leg(log);
    return robot_ok && support_ok ? Status::OK : Status::Error;
  }

  Status do_step(double, double, Logger& log) override { return check_support_leg(log) ? Status::OK : Status::Error; }

  void evaluate() override {
    // A get cannot return a status but an exception: the adapter turns it into fmi2Error.
    if (!valid_support_leg()) throw std::invalid_argument(support_leg_error());
    for (k::Leg leg : kLegs) {
      const k::JointVector& q = q_[index(leg)];
      LegOutputs& out = out_[index(leg)];
      const k::Mat4 foot = k::foot_to_waist(robot_, leg, q);
      out.foot = foot.block<3, 1>(0, 3);
      out.R = foot.block<3, 3>(0, 0);
      const k::LegPoints points = k::leg_points(robot_, leg, q);
      out.hip = points.hip;
      out.knee = points.knee;
      out.ankle = points.ankle;
    }
    // A robot without mass has no centre of mass: 0 until initialisation reports the total mass
    // (robot.waist.mass), rather than a NaN output failing the first read.
    com_ = k::total_mass(robot_) > 0 ? k::center_of_mass(robot_, q_[0], q_[1]) : k::Vec3::Zero();
    const k::Vec3& ankle = out_[support_leg_ - 1].ankle;
    ankle_to_hip_x_ = -ankle.x();
    ankle_to_hip_z_ = -ankle.z();
    ankle_to_other_x_ = out_[2 - support_leg_].ankle.x() - ankle.x();
  }

 private:
  static int index(k::Leg leg) { return static_cast<int>(leg); }
  bool valid_support_leg() const { return support_leg_ == 1 || support_leg_ == 2; }
  std::string support_leg_error() const {
    return cat("support_leg = ", support_leg_, " is invalid: it must be 1 (left) or 2 (right)");
  }
  bool check_support_leg(Logger& log) const {
    if (valid_support_leg()) return true;
    log.error(support_leg_error());
    return false;
  }

  k::RobotModel robot_ = k::default_robot();
  k::JointVector q_[2] = {k::JointVector::Zero(), k::JointVector::Zero()};
  LegOutputs out_[2];
  k::Vec3 com_ = k::Vec3::Zero();
  int support_leg_ = 1;
  double ankle_to_hip_x_ = 0, ankle_to_hip_z_ = 0, ankle_to_other_x_ = 0;
};

}  // namespace

DANY_FMU(KinematicsModel, "kinematics", "Forward kinematics of the Dany walker's legs and its centre of mass")
