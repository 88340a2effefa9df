dany_add_fmu(NAME pendulum SOURCES pendulum_fmu.cpp LIBS dany_pendulum dany_default_robot)
