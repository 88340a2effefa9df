dany_add_fmu(NAME robot SOURCES robot_fmu.cpp LIBS dany_robot dany_fmu_robot_parameters)
