# Benchmarks: timings are printed (human-readable and "BENCH name=... ns_per_call=..." lines), never asserted.
add_executable(bench_kinematics bench_kinematics.cpp)
target_link_libraries(bench_kinematics PRIVATE dany_default_robot)
set_target_properties(bench_kinematics PROPERTIES RUNTIME_OUTPUT_DIRECTORY ${CMAKE_BINARY_DIR}/bench)

add_executable(bench_gait bench_gait.cpp)
target_link_libraries(bench_gait PRIVATE dany_gait dany_default_robot)
set_target_properties(bench_gait PROPERTIES RUNTIME_OUTPUT_DIRECTORY ${CMAKE_BINARY_DIR}/bench)

add_executable(bench_fuzzy bench_fuzzy.cpp)
target_link_libraries(bench_fuzzy PRIVATE dany_fuzzy)
set_target_properties(bench_fuzzy PROPERTIES RUNTIME_OUTPUT_DIRECTORY ${CMAKE_BINARY_DIR}/bench)
