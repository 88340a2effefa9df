# The generic FMI 2.0 Co-Simulation adapter shared by every component FMU.
#   dany_fmu_common     variable table, modelDescription.xml writer, GUID (binding + adapter + generator)
#   dany_fmi2_adapter   the exported fmi2 functions (objects linked into each FMU's shared library)
#   dany_fmu_md_main    main() of each FMU's modelDescription.xml generator
add_library(dany_fmu_common STATIC src/variable_table.cpp src/model_description.cpp)
target_include_directories(dany_fmu_common PUBLIC include)

add_library(dany_fmi2_adapter OBJECT src/fmi2_adapter.cpp)
target_include_directories(dany_fmi2_adapter PRIVATE ${DANY_FMI_HEADERS})
target_link_libraries(dany_fmi2_adapter PUBLIC dany_fmu_common)

add_library(dany_fmu_md_main OBJECT src/model_description_main.cpp)
target_link_libraries(dany_fmu_md_main PUBLIC dany_fmu_common)

set_target_properties(dany_fmu_common dany_fmi2_adapter dany_fmu_md_main PROPERTIES
  CXX_VISIBILITY_PRESET hidden VISIBILITY_INLINES_HIDDEN ON POSITION_INDEPENDENT_CODE ON)
