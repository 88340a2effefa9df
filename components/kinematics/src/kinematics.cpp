// Forward kinematics: DH links, the leg frames, the twelve matrices and the joint points.
#include "dany/kinematics.hpp"

#include "leg_chain.hpp"

namespace dany::kinematics {

Mat4 dh_transform(const DHRow& row, double q) {
  Mat4 t = Mat4::Identity();
  detail::append_dh(t, row, q);
  return t;
}

LegFrames leg_frames(const RobotModel& robot, Leg leg, const JointVector& q) {
  const LegModel& m = robot.leg(leg);
  LegFrames out;
  Mat4 t = detail::base_transform(robot.hip_y(leg));
  out.frames[0] = t;
  for (int i = 0; i < kJoints; ++i) {
    detail::append_dh(t, m.dh[i], q[i]);
    out.frames[i + 1] = t;
  }
  out.foot = detail::append_tool(t);
  return out;
}

Mat4 foot_to_waist(const RobotModel& robot, Leg leg, const JointVector& q) {
  return detail::append_tool(detail::chain_prefix(robot, leg, q, kJoints));
}

Mat4 shank_to_waist(const RobotModel& robot, Leg leg, const JointVector& q) {
  return detail::chain_prefix(robot, leg, q, 3);
}

Mat4 thigh_to_waist(const RobotModel& robot, Leg leg, const JointVector& q) {
  return detail::chain_prefix(robot, leg, q, 2);
}

Mat4 waist_to_foot(const RobotModel& robot, Leg leg, const JointVector& q) {
  return detail::rigid_inverse(foot_to_waist(robot, leg, q));
}

Mat4 waist_to_shank(const RobotModel& robot, Leg leg, const JointVector& q) {
  return detail::rigid_inverse(shank_to_waist(robot, leg, q));
}

Mat4 waist_to_thigh(const RobotModel& robot, Leg leg, const JointVector& q) {
  return detail::rigid_inverse(thigh_to_waist(robot, leg, q));
}

LegPoints leg_points(const RobotModel& robot, Leg leg, const JointVector& q) {
  const LegModel& m = robot.leg(leg);
  Mat4 t = detail::base_transform(robot.hip_y(leg));
  LegPoints p;
  detail::append_dh(t, m.dh[0], q[0]);
  p.hip = t.topRightCorner<3, 1>();
  detail::append_dh(t, m.dh[1], q[1]);
  p.knee = t.topRightCorner<3, 1>();
  detail::append_dh(t, m.dh[2], q[2]);
  p.ankle = t.topRightCorner<3, 1>();
  detail::append_dh(t, m.dh[3], q[3]);
  detail::append_dh(t, m.dh[4], q[4]);
  p.foot = t.topRightCorner<3, 1>();  // the tool is a pure rotation
  return p;
}

}  // namespace dany::kinematics
