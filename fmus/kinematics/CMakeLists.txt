dany_add_fmu(NAME kinematics SOURCES kinematics_fmu.cpp LIBS dany_fmu_robot_parameters)
