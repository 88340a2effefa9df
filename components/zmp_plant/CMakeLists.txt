# NN ZMP plant core (pure C++17 + Eigen, no FMI): the NARX weights-file reader and validator, and
# the network's closed-loop simulation (docs/zmp_plant.md).
add_library(dany_zmp_plant STATIC src/narx_weights.cpp src/narx_plant.cpp)
target_include_directories(dany_zmp_plant PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include)
target_link_libraries(dany_zmp_plant PUBLIC Eigen3::Eigen)
target_compile_features(dany_zmp_plant PUBLIC cxx_std_17)
set_target_properties(dany_zmp_plant PROPERTIES POSITION_INDEPENDENT_CODE ON)
target_compile_options(dany_zmp_plant PRIVATE -Wall -Wextra -Wpedantic)

# The allocation check of the hot path (run by tests/test_zmp_plant.py): the sources again, with
# Eigen's runtime malloc guard and assertions on.
add_executable(zmp_plant_no_malloc_check check/no_malloc_check.cpp src/narx_weights.cpp src/narx_plant.cpp)
target_include_directories(zmp_plant_no_malloc_check PRIVATE ${CMAKE_CURRENT_SOURCE_DIR}/include)
target_link_libraries(zmp_plant_no_malloc_check PRIVATE Eigen3::Eigen)
target_compile_definitions(zmp_plant_no_malloc_check PRIVATE EIGEN_RUNTIME_NO_MALLOC)
target_compile_options(zmp_plant_no_malloc_check PRIVATE -UNDEBUG -Wall -Wextra -Wpedantic)
