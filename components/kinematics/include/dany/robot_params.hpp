// The robot description as a flat list of named SI parameters. These names are shared by the
// robot file (robots/*.toml, flattened by orchestrator/robot.py), the FMU parameter tables and
// the C API, so a parameter is spelled once for every consumer.
#pragma once

#include "dany/kinematics.hpp"

#include <string>

namespace dany::kinematics {

// Calls f(name, value_ref, unit, description) for every parameter of the robot model:
//   robot.hip_offset                              m
//   robot.<leg>.dh[i].a | .alpha | .d | .theta_offset   m | rad | m | rad   (i = 1..5)
//   robot.<leg>.<joint>.min | .max                rad
//   robot.waist.mass, robot.waist.com.x|y|z       kg, m
//   robot.<leg>.<link>.mass, robot.<leg>.<link>.com.x|y|z   kg, m
//   robot.foot.toe | .heel | .half_width          m
template <class F>
void for_each_robot_param(RobotModel& robot, F&& f) {
  f(std::string("robot.hip_offset"), robot.hip_offset, "m", std::string("lateral offset of each leg base from the waist centre"));
  for (Leg leg : {Leg::Left, Leg::Right}) {
    const std::string lp = std::string("robot.") + leg_name(leg) + ".";
    LegModel& m = robot.leg(leg);
    for (int i = 0; i < kJoints; ++i) {
      const std::string dp = lp + "dh[" + std::to_string(i + 1) + "].";
      const std::string row = std::string("DH row ") + std::to_string(i + 1) + " (" + joint_name(i) + ")";
      f(dp + "a", m.dh[i].a, "m", row + ": link length a");
      f(dp + "alpha", m.dh[i].alpha, "rad", row + ": link twist alpha");
      f(dp + "d", m.dh[i].d, "m", row + ": joint distance d");
      f(dp + "theta_offset", m.dh[i].theta_offset, "rad", row + ": offset added to the joint angle");
    }
    for (int j = 0; j < kJoints; ++j) {
      const std::string jp = lp + joint_name(j) + ".";
      f(jp + "min", m.limits[j].min, "rad", std::string("lower limit of ") + joint_name(j));
      f(jp + "max", m.limits[j].max, "rad", std::string("upper limit of ") + joint_name(j));
    }
  }
  auto link = [&f](const std::string& p, Link& l, const std::string& what) {
    f(p + "mass", l.mass, "kg", "mass of the " + what);
    f(p + "com.x", l.com.x(), "m", "centre of mass of the " + what + ", x in its frame");
    f(p + "com.y", l.com.y(), "m", "centre of mass of the " + what + ", y in its frame");
    f(p + "com.z", l.com.z(), "m", "centre of mass of the " + what + ", z in its frame");
  };
  link("robot.waist.", robot.waist, "waist (torso)");
  for (Leg leg : {Leg::Left, Leg::Right}) {
    for (int i = 0; i < kJoints; ++i) {
      link(std::string("robot.") + leg_name(leg) + "." + link_name(i) + ".", robot.leg(leg).links[i],
           std::string(leg_name(leg)) + " " + link_name(i));
    }
  }
  f(std::string("robot.foot.toe"), robot.foot.toe, "m", std::string("sole reach forward of the ankle"));
  f(std::string("robot.foot.heel"), robot.foot.heel, "m", std::string("sole reach behind the ankle"));
  f(std::string("robot.foot.half_width"), robot.foot.half_width, "m", std::string("half the sole width"));
}

}  // namespace dany::kinematics
