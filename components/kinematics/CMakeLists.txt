# Kinematics core (pure C++ + Eigen), the embedded default robot, and the C API for ctypes.
set(DANY_KINEMATICS_WARNINGS -Wall -Wextra -Wpedantic)

add_library(dany_kinematics STATIC
  src/kinematics.cpp
  src/inverse_kinematics.cpp
  src/mass_properties.cpp
  src/names.cpp)
target_include_directories(dany_kinematics PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include)
target_link_libraries(dany_kinematics PUBLIC Eigen3::Eigen)
target_compile_features(dany_kinematics PUBLIC cxx_std_17)
set_target_properties(dany_kinematics PROPERTIES POSITION_INDEPENDENT_CODE ON)
target_compile_options(dany_kinematics PRIVATE ${DANY_KINEMATICS_WARNINGS})

# DANY_DEFAULT_ROBOT_CPP is produced by the custom command in components/CMakeLists.txt. A custom
# command's rule only reaches targets of its own directory, so that directory's custom target
# dany_generate_default_robot (DEPENDS the file) is what makes it build before this library.
add_library(dany_default_robot STATIC ${DANY_DEFAULT_ROBOT_CPP})
target_link_libraries(dany_default_robot PUBLIC dany_kinematics)
if(TARGET dany_generate_default_robot)
  add_dependencies(dany_default_robot dany_generate_default_robot)
endif()
set_target_properties(dany_default_robot PROPERTIES POSITION_INDEPENDENT_CODE ON)
target_compile_options(dany_default_robot PRIVATE ${DANY_KINEMATICS_WARNINGS})

add_library(dany_kinematics_c SHARED c_api/dany_kinematics_c.cpp)
target_include_directories(dany_kinematics_c PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/c_api)
target_link_libraries(dany_kinematics_c PRIVATE dany_default_robot dany_kinematics)
target_compile_options(dany_kinematics_c PRIVATE ${DANY_KINEMATICS_WARNINGS})
set_target_properties(dany_kinematics_c PROPERTIES
  LIBRARY_OUTPUT_DIRECTORY ${CMAKE_BINARY_DIR}/lib
  C_VISIBILITY_PRESET hidden
  CXX_VISIBILITY_PRESET hidden
  VISIBILITY_INLINES_HIDDEN ON)
if(CMAKE_SYSTEM_NAME STREQUAL "Linux")
  # Export only the C API, not the C++ symbols of the static libraries linked in.
  target_link_options(dany_kinematics_c PRIVATE "LINKER:--exclude-libs,ALL")
endif()
