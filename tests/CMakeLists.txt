# Unit tests per room, simulation tests (real LCM on loopback, real ptys), replay tests.
# POSIX/GNU interfaces (openpty, timerfd, signalfd, SocketCAN, M_PI) for this folder's targets.
add_compile_definitions(_GNU_SOURCE)
# The library's own tests need only cmocka; the others run the tools and the daemon.
set(dirs libaxyb refine formats install)
if(AXYB_BUILD_TOOLS AND AXYB_BUILD_DAEMON)
  list(APPEND dirs cli daemon system drivers-ndi drivers-canopen package)
else()
  message(STATUS "axyb: the tests of the tools, the daemon and the drivers need "
                 "AXYB_BUILD_TOOLS=ON and AXYB_BUILD_DAEMON=ON: only libaxyb's tests are built")
endif()
foreach(dir IN LISTS dirs)
  if(EXISTS ${CMAKE_CURRENT_SOURCE_DIR}/${dir}/CMakeLists.txt)
    add_subdirectory(${dir})
  endif()
endforeach()
# Kinematic calibration (issue 14).
add_subdirectory(kinematics)
# Calibration from continuous motion (issue 13): the time offset between the streams.
add_subdirectory(timesync)
# Pose planning (issue 12).
add_subdirectory(plan)
