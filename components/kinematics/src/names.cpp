// The shared names of legs, joints, links and IK statuses.
#include "dany/kinematics.hpp"

namespace dany::kinematics {

const char* joint_name(int joint) {
  static constexpr const char* kNames[kJoints] = {"hip_roll", "hip_pitch", "knee", "ankle_pitch", "ankle_roll"};
  return joint >= 0 && joint < kJoints ? kNames[joint] : "unknown";
}

const char* leg_name(Leg leg) { return leg == Leg::Left ? "left" : "right"; }

const char* link_name(int link) {
  static constexpr const char* kNames[kJoints] = {"hip_bracket", "thigh", "shank", "ankle_bracket", "foot"};
  return link >= 0 && link < kJoints ? kNames[link] : "unknown";
}

const char* to_string(IkStatus status) {
  switch (status) {
    case IkStatus::Ok: return "ok";
    case IkStatus::OutOfReach: return "out of reach";
    case IkStatus::JointLimit: return "joint limit";
    case IkStatus::OrientationUnreachable: return "orientation unreachable";
    case IkStatus::UnsupportedStructure: return "unsupported structure";
    case IkStatus::InvalidInput: return "invalid input";
  }
  return "unknown";
}

}  // namespace dany::kinematics
