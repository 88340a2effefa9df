# The dany LCM message types (dany/*.lcm): bindings generated at build time by the lcm-gen of the
# venv's lcm wheel, nothing committed. Outputs, all under ${CMAKE_BINARY_DIR}/lcm_types:
#   python/dany/*.py       the Python package `dany` (orchestrator/lcm/types.py imports it)
#   cpp/dany/*.hpp         the C++ classes (header-only, with the wheel's lcm/lcm_coretypes.h)
#   lcm_vectors            test program: fixed messages of every type, hex encoded (tests/test_lcm_types.py)
#   java/dany/*.java, dany_types.jar   the Java classes, for lcm-spy (skipped without javac/jar)
# Each output is regenerated only when a .lcm file changes.

# The lcm wheel's install prefix (site-packages), asked of the venv's Python like the fmpy headers.
execute_process(
  COMMAND ${Python3_EXECUTABLE} -c "import lcm, os; print(os.path.dirname(os.path.dirname(lcm.__file__)))"
  OUTPUT_VARIABLE DANY_LCM_PREFIX OUTPUT_STRIP_TRAILING_WHITESPACE COMMAND_ERROR_IS_FATAL ANY)
# The wheel's CMake config: imported targets lcm-gen (its executable) and lcm-coretypes (headers only).
find_package(lcm 1.5 REQUIRED CONFIG PATHS "${DANY_LCM_PREFIX}/lib/lcm/cmake" NO_DEFAULT_PATH)
set(DANY_LCM_JAR "${DANY_LCM_PREFIX}/share/java/lcm.jar")

set(out ${CMAKE_BINARY_DIR}/lcm_types)
set(lcm_dir ${CMAKE_CURRENT_SOURCE_DIR}/dany)
file(GLOB lcm_files ${lcm_dir}/*.lcm)
list(SORT lcm_files)
# Re-run CMake when a .lcm file is added or removed (the folder's time changes), without the
# per-build glob check of CONFIGURE_DEPENDS.
set_property(DIRECTORY APPEND PROPERTY CMAKE_CONFIGURE_DEPENDS ${lcm_dir})

set(py_files ${out}/python/dany/__init__.py)
set(hpp_files)
set(java_files)
set(class_names)
foreach(lcm_file IN LISTS lcm_files)
  get_filename_component(name ${lcm_file} NAME_WE)
  list(APPEND py_files ${out}/python/dany/${name}.py)
  list(APPEND hpp_files ${out}/cpp/dany/${name}.hpp)
  list(APPEND java_files ${out}/java/dany/${name}.java)
  list(APPEND class_names ${name})
endforeach()

# Each language's folder is emptied first, so that a removed type leaves no stale file behind.
add_custom_command(
  OUTPUT ${py_files}
  COMMAND ${CMAKE_COMMAND} -E rm -rf ${out}/python/dany
  COMMAND lcm-gen -p --ppath ${out}/python ${lcm_files}
  DEPENDS ${lcm_files}
  COMMENT "lcm-gen: Python bindings of the dany LCM types"
  VERBATIM)
add_custom_command(
  OUTPUT ${hpp_files}
  COMMAND ${CMAKE_COMMAND} -E rm -rf ${out}/cpp/dany
  COMMAND lcm-gen -x --cpp-hpath ${out}/cpp --cpp-std c++11 ${lcm_files}
  DEPENDS ${lcm_files}
  COMMENT "lcm-gen: C++ bindings of the dany LCM types"
  VERBATIM)
add_custom_target(dany_lcm_types ALL DEPENDS ${py_files} ${hpp_files})

# The generated C++ classes, as an interface library (include <dany/zmp_t.hpp>).
add_library(dany_lcm_cpp INTERFACE)
target_include_directories(dany_lcm_cpp INTERFACE ${out}/cpp)
target_link_libraries(dany_lcm_cpp INTERFACE lcm-coretypes)
add_dependencies(dany_lcm_cpp dany_lcm_types)

# One fixed message of every type, encoded (and, with --recode, stdin's messages decoded and
# re-encoded): the C++ side of the cross-language tests.
add_executable(lcm_vectors test/lcm_vectors.cpp ${hpp_files})
target_link_libraries(lcm_vectors PRIVATE dany_lcm_cpp)
set_target_properties(lcm_vectors PROPERTIES RUNTIME_OUTPUT_DIRECTORY ${out})

# The Java classes for lcm-spy: lcm-gen -j, javac against the wheel's lcm.jar, jar.
find_program(DANY_JAVAC javac HINTS ENV JAVA_HOME PATH_SUFFIXES bin)
find_program(DANY_JAR jar HINTS ENV JAVA_HOME PATH_SUFFIXES bin)
if(NOT DANY_JAVAC)
  message(NOTICE "javac not found: build/lcm_types/dany_types.jar is skipped (lcm-spy will not decode dany types)")
elseif(NOT DANY_JAR)
  message(NOTICE "jar not found: build/lcm_types/dany_types.jar is skipped (lcm-spy will not decode dany types)")
elseif(NOT EXISTS ${DANY_LCM_JAR})
  message(NOTICE "lcm.jar not found in the lcm wheel: build/lcm_types/dany_types.jar is skipped (lcm-spy will not decode dany types)")
else()
  add_custom_command(
    OUTPUT ${java_files}
    COMMAND ${CMAKE_COMMAND} -E rm -rf ${out}/java/dany
    COMMAND lcm-gen -j --jpath ${out}/java ${lcm_files}
    DEPENDS ${lcm_files}
    COMMENT "lcm-gen: Java bindings of the dany LCM types"
    VERBATIM)
  add_custom_command(
    OUTPUT ${out}/dany_types.jar
    COMMAND ${CMAKE_COMMAND} -E rm -rf ${out}/java_classes
    COMMAND ${DANY_JAVAC} -nowarn -encoding UTF-8 --release 8 -Xlint:-options -cp ${DANY_LCM_JAR}
            -d ${out}/java_classes ${java_files}
    COMMAND ${DANY_JAR} cf ${out}/dany_types.jar -C ${out}/java_classes .
    DEPENDS ${java_files} ${DANY_LCM_JAR}
    COMMENT "javac, jar: build/lcm_types/dany_types.jar"
    VERBATIM)
  add_custom_target(dany_lcm_jar ALL DEPENDS ${out}/dany_types.jar)
endif()
