dany_add_fmu(NAME kinematics SOURCES kinematics_fmu.cpp LIBS dany_kinematics dany_default_robot)
