# The LCM wire contract. Bindings are generated at build time from the .lcm files and never
# committed, so C, Java and Python always carry the same fingerprints.
set(AXYB_LCM_TYPES tracker_pose_t joint_state_t pose_t calibration_t daemon_status_t command_t guidance_t)
set(gen ${CMAKE_CURRENT_BINARY_DIR})
set(lcm_files "")
set(c_sources "")
set(java_sources "")
set(py_sources "${gen}/python/axyb/__init__.py")
foreach(t IN LISTS AXYB_LCM_TYPES)
  list(APPEND lcm_files ${CMAKE_CURRENT_SOURCE_DIR}/${t}.lcm)
  list(APPEND c_sources ${gen}/c/axyb_${t}.c)
  list(APPEND java_sources ${gen}/java/axyb/${t}.java)
  list(APPEND py_sources ${gen}/python/axyb/${t}.py)
endforeach()

add_custom_command(
  OUTPUT ${c_sources}
  COMMAND ${CMAKE_COMMAND} -E make_directory ${gen}/c
  COMMAND ${LCM_GEN} -c --c-cpath ${gen}/c --c-hpath ${gen}/c ${lcm_files}
  DEPENDS ${lcm_files}
  COMMENT "lcm-gen: C bindings")
add_library(axyb_lcmtypes STATIC ${c_sources})
target_include_directories(axyb_lcmtypes PUBLIC ${gen}/c)
target_link_libraries(axyb_lcmtypes PUBLIC PkgConfig::LCM)
# Generated code: not ours to fix, but still compiled with the tree's warnings as errors, except
# the one lcm-gen 1.3.1 always trips (decode_array_cleanup ignores its pointer for fixed types).
set_target_properties(axyb_lcmtypes PROPERTIES POSITION_INDEPENDENT_CODE ON)
target_compile_options(axyb_lcmtypes PRIVATE -Wno-unused-parameter)
# lcm-gen 1.3.1's decoders memcpy into lcm_malloc(0) = NULL for an empty array (memcpy(NULL, src,
# 0)): harmless, but UBSan's nonnull-attribute check aborts on it, and every calibration message
# has empty arrays (the kinematic ones unless the geometry is calibrated, the residuals after a
# restore). Only the generated code is exempt; ours keeps the full check.
if(AXYB_SANITIZE OR AXYB_FUZZ)
  target_compile_options(axyb_lcmtypes PRIVATE -fno-sanitize=nonnull-attribute)
endif()

# The message authentication (axyb_auth.h): one implementation for axybd, the publishers and the
# tests, over the generated types.
add_library(axyb_auth STATIC auth.c)
target_include_directories(axyb_auth PUBLIC ${CMAKE_CURRENT_SOURCE_DIR})
target_link_libraries(axyb_auth PUBLIC axyb_lcmtypes PkgConfig::SODIUM)
# POSIX.1-2008 (O_CLOEXEC, O_NOFOLLOW) for the key files.
target_compile_definitions(axyb_auth PRIVATE _POSIX_C_SOURCE=200809L)
set_target_properties(axyb_auth PROPERTIES POSITION_INDEPENDENT_CODE ON)

add_custom_command(
  OUTPUT ${py_sources}
  COMMAND ${CMAKE_COMMAND} -E make_directory ${gen}/python
  COMMAND ${LCM_GEN} -p --ppath ${gen}/python ${lcm_files}
  DEPENDS ${lcm_files}
  COMMENT "lcm-gen: Python bindings")
add_custom_target(axyb_lcmtypes_python ALL DEPENDS ${py_sources})
set(AXYB_LCM_PYTHONPATH ${gen}/python CACHE INTERNAL "PYTHONPATH of the generated LCM types")

# Java: a jar of the types so lcm-spy decodes every axyb channel (tools/axyb-spy).
set(LCM_JAR /usr/share/java/lcm.jar)
if(Java_FOUND AND EXISTS ${LCM_JAR})
  set(jar ${gen}/axyb_lcmtypes.jar)
  add_custom_command(
    OUTPUT ${jar}
    COMMAND ${CMAKE_COMMAND} -E rm -rf ${gen}/java ${gen}/classes
    COMMAND ${CMAKE_COMMAND} -E make_directory ${gen}/java ${gen}/classes
    COMMAND ${LCM_GEN} -j --jpath ${gen}/java ${lcm_files}
    COMMAND ${Java_JAVAC_EXECUTABLE} -nowarn -cp ${LCM_JAR} -d ${gen}/classes ${java_sources}
    COMMAND ${Java_JAR_EXECUTABLE} cf ${jar} -C ${gen}/classes .
    DEPENDS ${lcm_files}
    COMMENT "lcm-gen + javac: axyb_lcmtypes.jar")
  add_custom_target(axyb_lcmtypes_java ALL DEPENDS ${jar})
  set(AXYB_LCM_JAR ${jar} CACHE INTERNAL "jar of the generated LCM types")
endif()
