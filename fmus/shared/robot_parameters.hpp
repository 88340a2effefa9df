// FMU glue shared by every component that carries the robot description (kinematics, gait, …):
// its parameters, declared once from for_each_robot_param with the default robot as start
// values, and their validation at initialisation.
#pragma once

#include "dany/fmu/model.hpp"
#include "dany/kinematics.hpp"

namespace dany::fmu {

// Declares every robot.* parameter (fixed, SI units, described), bound to `robot`'s fields.
void declare_robot_parameters(VariableTable& table, kinematics::RobotModel& robot);

// Logs one error per infeasible parameter (naming it and the limit); false if any.
bool validate_robot_parameters(const kinematics::RobotModel& robot, Logger& log);

}  // namespace dany::fmu
