# The math. C11 public headers, C++17 + Eigen inside; no files, sockets, time or LCM.
add_library(axyb STATIC
  src/status.cpp
  src/transform.cpp
  src/fk.cpp
  src/check.cpp
  src/solve.cpp
  src/zhuang.cpp
  src/shah.cpp
  src/li.cpp
  src/refine.cpp)
# The built-in robot models (puma560, ur5e, ur10e, panda).
target_sources(axyb PRIVATE src/models.cpp)
# Kinematic calibration (issue 14): the robot's geometry beside BASE and TOOL.
target_sources(axyb PRIVATE src/kinematics.cpp)
# Calibration from continuous motion (issue 13): the time offset between the streams.
target_sources(axyb PRIVATE src/timesync.cpp)
# Pose planning (issue 12): optimal design on the Fisher information, for axyb-plan and axybd.
target_sources(axyb PRIVATE src/plan.cpp)
# Drift watch (issue 12): a station against a calibration's prediction, which side moved.
target_sources(axyb PRIVATE src/drift.cpp)
target_include_directories(axyb PUBLIC $<BUILD_INTERFACE:${CMAKE_CURRENT_SOURCE_DIR}/include>
                                PRIVATE ${CMAKE_CURRENT_SOURCE_DIR}/src)
# Eigen is header-only and private: installed consumers never need it.
target_link_libraries(axyb PRIVATE $<BUILD_INTERFACE:Eigen3::Eigen>)
# The refinement of ml/auto, one idea per file (src/refine.hpp; refine.cpp is listed above).
target_sources(axyb PRIVATE src/refine_lin.cpp src/refine_lm.cpp src/refine_robust.cpp)
# The per-pair loops of the solvers are the library's hot path: -O3 (loop vectorisation with the
# dynamic cost model, more inlining) makes a large linear solve faster than -O2 does (figures:
# bench/solve/README.md). Optimised configurations only; Debug and the sanitizer build keep
# their flags.
target_compile_options(axyb PRIVATE $<$<CONFIG:Release,RelWithDebInfo>:-O3>)
# No exceptions may cross the C boundary: every entry point catches; -fno-exceptions is not used
# because Eigen's allocation can throw std::bad_alloc, which the entry points turn into ENOMEM.
set_target_properties(axyb PROPERTIES POSITION_INDEPENDENT_CODE ON)
# C callers link libstdc++ through this target.
target_link_libraries(axyb INTERFACE stdc++ m)

# axyb/version.h from project(VERSION), and axyb_version() behind it.
configure_file(include/axyb/version.h.in ${CMAKE_CURRENT_BINARY_DIR}/include/axyb/version.h @ONLY)
target_sources(axyb PRIVATE src/version.cpp)
target_include_directories(axyb PUBLIC $<BUILD_INTERFACE:${CMAKE_CURRENT_BINARY_DIR}/include>
                                       $<INSTALL_INTERFACE:${CMAKE_INSTALL_INCLUDEDIR}>)

# The shared library: the same (position-independent) objects, SONAME libaxyb.so.MAJOR.MINOR
# while the major version is 0 (a minor release may change the ABI), exporting only axyb_*.
# In-tree programs and tests link the static library (tests reach private entry points).
if(AXYB_BUILD_SHARED)
  axyb_add_shared(axyb axyb_shared PRIVATE m)
endif()

if(AXYB_HAVE_FORMATS AND EXISTS ${CMAKE_CURRENT_SOURCE_DIR}/formats/CMakeLists.txt)
  add_subdirectory(formats)
endif()
