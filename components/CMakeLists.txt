# The embedded default robot, generated from robots/dany.toml by the same loader that validates
# robot files at run time (one implementation of the robot-file rules).
set(DANY_DEFAULT_ROBOT_CPP ${DANY_GENERATED_DIR}/default_robot.cpp)
add_custom_command(
  OUTPUT ${DANY_DEFAULT_ROBOT_CPP}
  COMMAND ${Python3_EXECUTABLE} -m orchestrator.robot --emit-cpp robots/dany.toml -o ${DANY_DEFAULT_ROBOT_CPP}
  DEPENDS ${PROJECT_SOURCE_DIR}/robots/dany.toml ${PROJECT_SOURCE_DIR}/orchestrator/robot.py
          ${PROJECT_SOURCE_DIR}/orchestrator/quantities.py
  WORKING_DIRECTORY ${PROJECT_SOURCE_DIR}
  COMMENT "Generating the default robot from robots/dany.toml"
  VERBATIM)
# A custom command's rule reaches only targets of its own directory: this target carries it to
# dany_default_robot (components/kinematics), which depends on it.
add_custom_target(dany_generate_default_robot DEPENDS ${DANY_DEFAULT_ROBOT_CPP})

add_subdirectory(kinematics)
add_subdirectory(servo)
add_subdirectory(pendulum)
add_subdirectory(gait)
add_subdirectory(zmp_plant)
add_subdirectory(robot)
add_subdirectory(fuzzy)
