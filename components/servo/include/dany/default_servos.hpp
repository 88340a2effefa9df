// The embedded default servos: the [servos] section of robots/dany.toml, validated and converted
// to C++ at build time (orchestrator/robot.py --emit-servo-cpp), with the joint limits of the
// default robot, so the servo FMU's start values always equal the robot file's values.
#pragma once

#include "dany/servo.hpp"

namespace dany::servo {

ServoConfig default_servos();

// The servo named in the robot file (e.g. "Hitec HS-645MG") and the robot file itself.
const char* default_servo_model();
const char* default_servos_source();

}  // namespace dany::servo
