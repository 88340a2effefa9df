// Total mass and whole-robot centre of mass.
#include "dany/kinematics.hpp"

#include "leg_chain.hpp"

#include <limits>

namespace dany::kinematics {

double total_mass(const RobotModel& robot) {
  double m = robot.waist.mass;
  for (const LegModel& leg : robot.legs) {
    for (const Link& link : leg.links) m += link.mass;
  }
  return m;
}

namespace {

// Sum of m * com (waist frame) over one leg's links; links[i] sits in frame i+1, the foot in the tool frame.
Vec3 leg_mass_moment(const RobotModel& robot, Leg leg, const JointVector& q) {
  const LegModel& m = robot.leg(leg);
  Mat4 t = detail::base_transform(robot.hip_y(leg));
  Vec3 moment = Vec3::Zero();
  for (int i = 0; i < kJoints - 1; ++i) {
    detail::append_dh(t, m.dh[i], q[i]);
    moment += m.links[i].mass * (t.topLeftCorner<3, 3>() * m.links[i].com + t.topRightCorner<3, 1>());
  }
  detail::append_dh(t, m.dh[kJoints - 1], q[kJoints - 1]);
  const Mat4 foot = detail::append_tool(t);
  const Link& f = m.links[kJoints - 1];
  moment += f.mass * (foot.topLeftCorner<3, 3>() * f.com + foot.topRightCorner<3, 1>());
  return moment;
}

}  // namespace

Vec3 center_of_mass(const RobotModel& robot, const JointVector& q_left, const JointVector& q_right) {
  const double m = total_mass(robot);
  // A massless robot has no centre of mass; NaN rather than a plausible-looking point.
  if (!(m > 0)) return Vec3::Constant(std::numeric_limits<double>::quiet_NaN());
  const Vec3 moment = robot.waist.mass * robot.waist.com + leg_mass_moment(robot, Leg::Left, q_left) +
                      leg_mass_moment(robot, Leg::Right, q_right);
  return moment / m;
}

}  // namespace dany::kinematics
