#include "robot_parameters.hpp"

#include "dany/robot_params.hpp"

#include <cmath>
#include <string>

namespace dany::fmu {

namespace k = dany::kinematics;

void declare_robot_parameters(VariableTable& t, k::RobotModel& robot) {
  k::for_each_robot_param(robot, [&t](const std::string& name, double& value, const char* unit, const std::string& what) {
    t.parameter(name, value).unit(unit).description(what);
  });
}

bool validate_robot_parameters(const k::RobotModel& robot_in, Logger& log) {
  k::RobotModel robot = robot_in;  // for_each_robot_param visits mutable fields
  bool ok = true;
  auto reject = [&](const std::string& name, double value, const std::string& rule) {
    log.error(cat("infeasible parameter ", name, " = ", value, ": ", rule));
    ok = false;
  };
  auto ends_with = [](const std::string& s, const std::string& end) {
    return s.size() >= end.size() && s.compare(s.size() - end.size(), end.size(), end) == 0;
  };
  k::for_each_robot_param(robot, [&](const std::string& name, double& value, const char*, const std::string&) {
    if (!std::isfinite(value)) {
      reject(name, value, "must be finite");
    } else if (ends_with(name, ".mass") && value < 0) {
      reject(name, value, "a mass must be >= 0 kg");
    } else if (ends_with(name, "].a") && value < 0) {
      reject(name, value, "a DH link length must be >= 0 m");
    }
  });
  if (!(robot.hip_offset > 0)) reject("robot.hip_offset", robot.hip_offset, "must be > 0 m");
  if (!(robot.foot.half_width > 0)) reject("robot.foot.half_width", robot.foot.half_width, "must be > 0 m");
  if (robot.foot.toe < 0) reject("robot.foot.toe", robot.foot.toe, "must be >= 0 m");
  if (robot.foot.heel < 0) reject("robot.foot.heel", robot.foot.heel, "must be >= 0 m");
  for (k::Leg leg : {k::Leg::Left, k::Leg::Right}) {
    for (int j = 0; j < k::kJoints; ++j) {
      const k::JointLimit& l = robot.leg(leg).limits[j];
      if (!(l.min < l.max)) {
        const std::string p = std::string("robot.") + k::leg_name(leg) + "." + k::joint_name(j);
        reject(p + ".min", l.min, cat("must be below ", p, ".max = ", l.max));
      }
    }
  }
  if (ok && !(k::total_mass(robot) > 0)) reject("robot.waist.mass", robot.waist.mass, "the total mass must be > 0 kg");
  return ok;
}

}  // namespace dany::fmu
