// Internal building blocks of the leg chain, shared by FK, IK and the mass properties.
#pragma once

#include "dany/kinematics.hpp"

#include <cmath>

namespace dany::kinematics::detail {

// Trans(0, hip_y, 0) * RotY(+90 deg): the base x axis points down the leg, z forward (roll axis).
inline Mat4 base_transform(double hip_y) {
  Mat4 t;
  t << 0, 0, 1, 0,
       0, 1, 0, hip_y,
      -1, 0, 0, 0,
       0, 0, 0, 1;
  return t;
}

// The constant tool RotY(-90 deg) * RotZ(180 deg) as a 3x3 rotation.
inline Mat3 tool_rotation() {
  Mat3 r;
  r << 0, 0, -1,
       0, -1, 0,
      -1, 0, 0;
  return r;
}

// t = t * L(row, q) in place, column by column: Rz(theta) mixes columns 0 and 1, Tz(d) and Tx(a)
// move the origin along the current z and the new x, Rx(alpha) mixes columns 1 and 2. General
// for any DH row; the bottom row stays (0 0 0 1) because the columns carry it along.
inline void append_dh(Mat4& t, const DHRow& row, double q) {
  const double theta = q + row.theta_offset;
  const double ct = std::cos(theta), st = std::sin(theta);
  const double ca = std::cos(row.alpha), sa = std::sin(row.alpha);
  const Eigen::Vector4d x = ct * t.col(0) + st * t.col(1);
  const Eigen::Vector4d y = ct * t.col(1) - st * t.col(0);
  t.col(3) += row.d * t.col(2) + row.a * x;
  t.col(0) = x;
  t.col(1) = ca * y + sa * t.col(2);
  t.col(2) = ca * t.col(2) - sa * y;
}

// frame * tool, using the tool's column permutation: (x, y, z) -> (-z, -y, -x).
inline Mat4 append_tool(const Mat4& frame) {
  Mat4 f;
  f.col(0) = -frame.col(2);
  f.col(1) = -frame.col(1);
  f.col(2) = -frame.col(0);
  f.col(3) = frame.col(3);
  return f;
}

// Base and the first n links of one leg.
inline Mat4 chain_prefix(const RobotModel& robot, Leg leg, const JointVector& q, int n) {
  const LegModel& m = robot.leg(leg);
  Mat4 t = base_transform(robot.hip_y(leg));
  for (int i = 0; i < n; ++i) append_dh(t, m.dh[i], q[i]);
  return t;
}

// Inverse of a rigid transform: (R, p)^-1 = (R^T, -R^T p).
inline Mat4 rigid_inverse(const Mat4& t) {
  Mat4 inv = Mat4::Identity();
  const Mat3 rt = t.topLeftCorner<3, 3>().transpose();
  inv.topLeftCorner<3, 3>() = rt;
  inv.topRightCorner<3, 1>() = -rt * t.topRightCorner<3, 1>();
  return inv;
}

}  // namespace dany::kinematics::detail
