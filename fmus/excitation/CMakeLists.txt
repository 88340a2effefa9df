dany_add_fmu(NAME excitation SOURCES excitation_fmu.cpp LIBS dany_excitation)
