// Analytic IK of one 5-DOF leg (roll, three parallel pitches, roll); docs/kinematics.md derives it.
#include "dany/kinematics.hpp"

#include "leg_chain.hpp"

#include <algorithm>
#include <cmath>
#include <cstdarg>
#include <cstdio>
#include <limits>

namespace dany::kinematics {
namespace {

constexpr double kPi = 3.14159265358979323846;
constexpr double kLengthTol = 1e-12;    // m: "zero" for d and a5
constexpr double kAngleTol = 1e-12;     // cos/sin of a twist that must be 0 or +-1
constexpr double kReachTol = 1e-12;     // slack on the law-of-cosines argument at full stretch / fold
constexpr double kLimitTol = 1e-10;     // rad: an angle this close outside a limit is put on it
constexpr double kCheckTol = 1e-9;      // m and rad: the FK check of every solution
constexpr double kRotationTol = 1e-9;   // how far from orthonormal an input rotation may be

IkResult failure(IkStatus status, int joint, const char* fmt, ...) __attribute__((format(printf, 3, 4)));

IkResult failure(IkStatus status, int joint, const char* fmt, ...) {
  IkResult r;
  r.status = status;
  r.joint = joint;
  r.q.setConstant(std::numeric_limits<double>::quiet_NaN());  // nothing usable by accident
  char buf[256];
  va_list args;
  va_start(args, fmt);
  std::vsnprintf(buf, sizeof buf, fmt, args);
  va_end(args);
  r.reason = buf;
  return r;
}

// The structure the closed form needs: d = 0, a5 = 0, twists (+-90, 0, 0, +-90, any), a2, a3 > 0.
bool supported_structure(const LegModel& m, IkResult& why) {
  for (int i = 0; i < kJoints; ++i) {
    const DHRow& r = m.dh[i];
    if (!std::isfinite(r.a) || !std::isfinite(r.alpha) || !std::isfinite(r.d) || !std::isfinite(r.theta_offset)) {
      why = failure(IkStatus::UnsupportedStructure, -1, "DH row %d (%s) has a non-finite parameter", i + 1,
                    joint_name(i));
      return false;
    }
    if (std::abs(r.d) > kLengthTol) {
      why = failure(IkStatus::UnsupportedStructure, -1, "DH row %d (%s): the analytic IK needs d = 0 (is %g m)",
                    i + 1, joint_name(i), r.d);
      return false;
    }
  }
  for (int i : {0, 3}) {
    if (std::abs(std::cos(m.dh[i].alpha)) > kAngleTol) {
      why = failure(IkStatus::UnsupportedStructure, -1,
                    "DH row %d (%s): the analytic IK needs alpha = +-90 deg (is %.6g rad)", i + 1, joint_name(i),
                    m.dh[i].alpha);
      return false;
    }
  }
  for (int i : {1, 2}) {
    if (std::abs(std::sin(m.dh[i].alpha)) > kAngleTol || std::cos(m.dh[i].alpha) < 0) {
      why = failure(IkStatus::UnsupportedStructure, -1,
                    "DH row %d (%s): the analytic IK needs alpha = 0 (parallel pitch axes; is %.6g rad)", i + 1,
                    joint_name(i), m.dh[i].alpha);
      return false;
    }
  }
  if (std::abs(m.dh[4].a) > kLengthTol) {
    why = failure(IkStatus::UnsupportedStructure, -1, "DH row 5 (ankle_roll): the analytic IK needs a = 0 (is %g m)",
                  m.dh[4].a);
    return false;
  }
  if (!(m.dh[1].a > 0) || !(m.dh[2].a > 0)) {
    why = failure(IkStatus::UnsupportedStructure, -1,
                  "the analytic IK needs thigh and shank lengths > 0 (a2 = %g m, a3 = %g m)", m.dh[1].a, m.dh[2].a);
    return false;
  }
  return true;
}

bool valid_rotation(const Mat3& r) {
  return r.allFinite() && (r.transpose() * r - Mat3::Identity()).cwiseAbs().maxCoeff() < kRotationTol &&
         r.determinant() > 0;
}

// Angle of the rotation a^T b (atan2 form: acos loses precision near zero).
double rotation_distance(const Mat3& a, const Mat3& b) {
  const Mat3 d = a.transpose() * b;
  const Vec3 axis(d(2, 1) - d(1, 2), d(0, 2) - d(2, 0), d(1, 0) - d(0, 1));
  return std::atan2(0.5 * axis.norm(), 0.5 * (d.trace() - 1.0));
}

Mat3 rot_x(double a) { return Eigen::AngleAxisd(a, Vec3::UnitX()).toRotationMatrix(); }
Mat3 rot_z(double a) { return Eigen::AngleAxisd(a, Vec3::UnitZ()).toRotationMatrix(); }

double wrap(double a) { return std::remainder(a, 2 * kPi); }

// Puts q inside [min, max] if it, or q -+ 2 pi, is there (allowing kLimitTol); else reports the joint.
bool within_limit(int joint, const JointLimit& lim, double& q, IkResult& why) {
  for (double candidate : {q, q - 2 * kPi, q + 2 * kPi}) {
    if (candidate >= lim.min - kLimitTol && candidate <= lim.max + kLimitTol) {
      q = std::clamp(candidate, lim.min, lim.max);
      return true;
    }
  }
  if (q > lim.max) {
    why = failure(IkStatus::JointLimit, joint, "%s = %.4g rad exceeds max %.4g rad", joint_name(joint), q, lim.max);
  } else {
    why = failure(IkStatus::JointLimit, joint, "%s = %.4g rad is below min %.4g rad", joint_name(joint), q, lim.min);
  }
  return false;
}

}  // namespace

IkResult inverse_kinematics(const RobotModel& robot, Leg leg, const Vec3& foot_position,
                             const Mat3& foot_orientation) {
  if (!foot_position.allFinite() || !foot_orientation.allFinite()) {
    return failure(IkStatus::InvalidInput, -1, "the foot target contains NaN or infinity");
  }
  if (!valid_rotation(foot_orientation)) {
    return failure(IkStatus::InvalidInput, -1, "the foot orientation is not a rotation matrix");
  }
  const LegModel& m = robot.leg(leg);
  IkResult why;
  if (!supported_structure(m, why)) return why;

  // Hip roll: the whole leg lies in the plane through the roll axis (base z) and the foot.
  const Mat4 base = detail::base_transform(robot.hip_y(leg));
  const Vec3 rb = base.topLeftCorner<3, 3>().transpose() * (foot_position - base.topRightCorner<3, 1>());
  if (!(rb.x() > kCheckTol)) {
    return failure(IkStatus::OutOfReach, -1,
                   "the foot target is not below the hip roll axis (it is %.4g m above the hip); "
                   "the leg can only reach below it",
                   -rb.x());
  }
  const double theta1 = std::atan2(rb.y(), rb.x());
  Mat4 frame1 = base;
  detail::append_dh(frame1, DHRow{m.dh[0].a, m.dh[0].alpha, 0.0, 0.0}, theta1);
  const Mat3 r1 = frame1.topLeftCorner<3, 3>();

  // Orientation: the rest of the chain rotates by Rz(phi) Rx(alpha4) Rz(theta5), phi = theta2+theta3+theta4.
  const Mat3 mrest = r1.transpose() * foot_orientation * detail::tool_rotation().transpose() *
                     rot_x(m.dh[4].alpha).transpose();
  const double s4 = std::sin(m.dh[3].alpha);
  const double phi = std::atan2(mrest(0, 2) / s4, -mrest(1, 2) / s4);
  const double theta5 = std::atan2(mrest(2, 0) / s4, mrest(2, 1) / s4);
  const double orientation_error = rotation_distance(rot_z(phi) * rot_x(m.dh[3].alpha) * rot_z(theta5), mrest);
  if (!(orientation_error < kCheckTol)) {
    return failure(IkStatus::OrientationUnreachable, -1,
                   "the foot orientation is unreachable: the leg has no yaw joint and its roll-pitch-roll "
                   "match misses the target by %.4g rad",
                   orientation_error);
  }

  // Position in the pitch plane (frame 1 x-y); subtract link 4 to get the ankle pitch axis.
  const Vec3 p1 = r1.transpose() * (foot_position - frame1.topRightCorner<3, 1>());
  const double a2 = m.dh[1].a, a3 = m.dh[2].a, a4 = m.dh[3].a;
  const double x = p1.x() - a4 * std::cos(phi), y = p1.y() - a4 * std::sin(phi);
  const double dist = std::hypot(x, y);
  const double cos3 = (dist * dist - a2 * a2 - a3 * a3) / (2 * a2 * a3);
  if (cos3 > 1 + kReachTol) {
    return failure(IkStatus::OutOfReach, -1,
                   "the foot target is out of reach: the ankle pitch axis would be %.4g m from the hip pitch axis, "
                   "beyond the leg's reach of %.4g m (thigh + shank)",
                   dist, a2 + a3);
  }
  if (cos3 < -1 - kReachTol) {
    return failure(IkStatus::OutOfReach, -1,
                   "the foot target is out of reach: the ankle pitch axis would be %.4g m from the hip pitch axis, "
                   "closer than the leg's minimum reach of %.4g m (|thigh - shank|)",
                   dist, std::abs(a2 - a3));
  }
  // Knee-forward branch: the knee lies on the waist-forward side of the hip-ankle line.
  const double forward = r1(0, 1) >= 0 ? 1.0 : -1.0;  // waist-x component of the frame-1 y axis
  const double theta3 = -forward * std::acos(std::clamp(cos3, -1.0, 1.0));
  const double theta2 = std::atan2(y, x) - std::atan2(a3 * std::sin(theta3), a2 + a3 * std::cos(theta3));
  const double theta4 = phi - theta2 - theta3;

  const double theta[kJoints] = {theta1, theta2, theta3, theta4, theta5};
  IkResult result;
  for (int i = 0; i < kJoints; ++i) {
    double q = wrap(theta[i] - m.dh[i].theta_offset);
    if (!within_limit(i, m.limits[i], q, why)) return why;
    result.q[i] = q;
  }

  // Never hand out an unchecked answer: the FK of the solution must hit the target.
  const Mat4 fk = foot_to_waist(robot, leg, result.q);
  const double position_error = (fk.topRightCorner<3, 1>() - foot_position).norm();
  const double rotation_error = rotation_distance(fk.topLeftCorner<3, 3>(), foot_orientation);
  if (!(position_error < kCheckTol) || !(rotation_error < kCheckTol)) {
    return failure(IkStatus::UnsupportedStructure, -1,
                   "the closed-form solution failed its FK check "
                   "(position error %.3g m, orientation error %.3g rad)",
                   position_error, rotation_error);
  }
  result.status = IkStatus::Ok;
  return result;
}

}  // namespace dany::kinematics
