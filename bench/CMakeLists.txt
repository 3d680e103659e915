# Benchmarks print figures; they are built with the tree but never run as tests.
# POSIX/GNU interfaces (openpty, timerfd, signalfd, SocketCAN, M_PI) for this folder's targets.
add_compile_definitions(_GNU_SOURCE)
foreach(dir solve refine daemon continuous drivers-ndi drivers-canopen)
  if(EXISTS ${CMAKE_CURRENT_SOURCE_DIR}/${dir}/CMakeLists.txt)
    add_subdirectory(${dir})
  endif()
endforeach()
add_subdirectory(models)
# Kinematic calibration (issue 14).
add_subdirectory(kinematics)
# Calibration from continuous motion (issue 13).
add_subdirectory(timesync)
# Pose planning (issue 12).
add_subdirectory(plan)
# axybd's live guidance (issue 12).
add_subdirectory(guidance)
# Drift watch (issue 12).
add_subdirectory(drift)
