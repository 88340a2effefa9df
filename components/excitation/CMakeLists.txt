# Excitation signal core (pure C++17, no FMI): PRBS from a maximal-length LFSR and the multisine
# with random phases and an exact peak normalisation (docs/excitation.md).
add_library(dany_excitation STATIC src/excitation.cpp)
target_include_directories(dany_excitation PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include)
target_compile_features(dany_excitation PUBLIC cxx_std_17)
set_target_properties(dany_excitation PROPERTIES POSITION_INDEPENDENT_CODE ON)
target_compile_options(dany_excitation PRIVATE -Wall -Wextra -Wpedantic)
