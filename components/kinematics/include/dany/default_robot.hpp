// The embedded default robot: robots/dany.toml, validated and converted to C++ at build time
// (orchestrator/robot.py --emit-cpp), so FMU start values always equal the robot file's values.
#pragma once

#include "dany/kinematics.hpp"

namespace dany::kinematics {

RobotModel default_robot();

// The robot file the defaults were generated from, relative to the source tree.
const char* default_robot_source();

}  // namespace dany::kinematics
