dany_add_fmu(NAME servo SOURCES servo_fmu.cpp LIBS dany_default_servos dany_fmu_robot_parameters)
