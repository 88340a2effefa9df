# Gait core (pure C++ + Eigen): the walking pattern, its feasibility check and the balance
# offset. Its joint commands come from the kinematics core's inverse kinematics, linked here.
add_library(dany_gait STATIC
  src/gait.cpp
  src/feasibility.cpp)
target_include_directories(dany_gait PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include)
target_link_libraries(dany_gait PUBLIC dany_kinematics)
target_compile_features(dany_gait PUBLIC cxx_std_17)
set_target_properties(dany_gait PROPERTIES POSITION_INDEPENDENT_CODE ON)
target_compile_options(dany_gait PRIVATE -Wall -Wextra -Wpedantic)
