# Native helpers of the Python orchestrator, loaded with ctypes (build/lib).
add_library(dany_csv SHARED csv_rows.cpp)
set_target_properties(dany_csv PROPERTIES LIBRARY_OUTPUT_DIRECTORY ${CMAKE_BINARY_DIR}/lib
  CXX_VISIBILITY_PRESET hidden)
