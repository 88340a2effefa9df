# FMI 2.0 Co-Simulation FMUs. Each one is a model binding (its variable table and model code, see
# common/include/dany/fmu/model.hpp) on top of the generic adapter in common/.
add_subdirectory(common)

# dany_add_fmu(NAME <modelIdentifier> SOURCES <binding.cpp...> [LIBS <libs...>] [RESOURCES <files...>]
#              [OUTPUT_DIR <dir>])
# Builds <id>.so (no "lib" prefix, only the fmi2 functions exported) and the generator
# <id>_model_description, generates modelDescription.xml from the variable table, and zips
#   modelDescription.xml, binaries/linux64/<id>.so, resources/<files>
# into <OUTPUT_DIR>/<id>.fmu (default ${DANY_FMU_OUTPUT_DIR}). Incremental: an unchanged binding
# rebuilds nothing, an unchanged description is not rewritten, the zip is only redone when a part
# of it changed.
function(dany_add_fmu)
  cmake_parse_arguments(FMU "" "NAME;OUTPUT_DIR" "SOURCES;LIBS;RESOURCES" ${ARGN})
  if(NOT FMU_NAME OR NOT FMU_SOURCES)
    message(FATAL_ERROR "dany_add_fmu: NAME and SOURCES are required")
  endif()
  if(NOT FMU_OUTPUT_DIR)
    set(FMU_OUTPUT_DIR ${DANY_FMU_OUTPUT_DIR})
  endif()
  set(id ${FMU_NAME})
  set(stage ${CMAKE_CURRENT_BINARY_DIR}/${id}_fmu)  # the unzipped FMU
  set(fmu ${FMU_OUTPUT_DIR}/${id}.fmu)

  # The binding, compiled once for the shared library and for the generator.
  add_library(${id}_model OBJECT ${FMU_SOURCES})
  target_link_libraries(${id}_model PUBLIC dany_fmu_common ${FMU_LIBS})

  add_library(${id} SHARED)
  target_link_libraries(${id} PRIVATE ${id}_model dany_fmi2_adapter)
  # Export the fmi2 functions only (also hides the symbols of the static core libraries).
  set(exports ${CMAKE_CURRENT_FUNCTION_LIST_DIR}/common/fmi2_exports.map)
  target_link_options(${id} PRIVATE -Wl,--version-script=${exports} -Wl,--no-undefined)
  set_target_properties(${id} PROPERTIES PREFIX "" LIBRARY_OUTPUT_DIRECTORY ${stage}/binaries/linux64
    LINK_DEPENDS ${exports})

  add_executable(${id}_model_description)
  target_link_libraries(${id}_model_description PRIVATE ${id}_model dany_fmu_md_main)

  set_target_properties(${id}_model ${id} ${id}_model_description PROPERTIES
    CXX_VISIBILITY_PRESET hidden VISIBILITY_INLINES_HIDDEN ON)

  add_custom_command(
    OUTPUT ${stage}/modelDescription.xml
    COMMAND ${id}_model_description ${stage}/modelDescription.xml
    DEPENDS ${id}_model_description
    COMMENT "Generating modelDescription.xml of ${id}"
    VERBATIM)

  set(parts modelDescription.xml binaries)
  set(part_files ${stage}/modelDescription.xml)
  foreach(resource IN LISTS FMU_RESOURCES)
    get_filename_component(source ${resource} ABSOLUTE)
    get_filename_component(name ${resource} NAME)
    add_custom_command(
      OUTPUT ${stage}/resources/${name}
      COMMAND ${CMAKE_COMMAND} -E copy_if_different ${source} ${stage}/resources/${name}
      DEPENDS ${source}
      VERBATIM)
    list(APPEND part_files ${stage}/resources/${name})
  endforeach()
  if(FMU_RESOURCES)
    list(APPEND parts resources)
  endif()

  add_custom_command(
    OUTPUT ${fmu}
    COMMAND ${CMAKE_COMMAND} -E make_directory ${FMU_OUTPUT_DIR}
    COMMAND ${CMAKE_COMMAND} -E rm -f ${fmu}
    COMMAND ${CMAKE_COMMAND} -E tar cf ${fmu} --format=zip ${parts}
    WORKING_DIRECTORY ${stage}
    DEPENDS ${part_files} ${id}
    COMMENT "Packaging ${id}.fmu"
    VERBATIM)
  add_custom_target(${id}_fmu ALL DEPENDS ${fmu})
endfunction()

add_subdirectory(shared)
add_subdirectory(kinematics)
add_subdirectory(servo)
add_subdirectory(pendulum)
add_subdirectory(gait)
add_subdirectory(zmp_plant)
add_subdirectory(robot)
add_subdirectory(fuzzy)
add_subdirectory(excitation)
