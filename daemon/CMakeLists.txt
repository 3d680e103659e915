# axybd: the calibration daemon. The modules live in a static library so the unit tests
# (tests/daemon) link exactly the code the daemon runs.
# POSIX/GNU interfaces (openpty, timerfd, signalfd, SocketCAN, M_PI) for this folder's targets.
add_compile_definitions(_GNU_SOURCE)
find_package(Threads REQUIRED) # lcmrx.c: the input reader thread; continuous.c's worker
add_library(axybd_core STATIC
  config.c
  station.c
  source.c
  store.c
  notify.c
  loop.c
  inputs.c
  policy.c
  guidance.c
  publish.c
  commands.c
  lcmlink.c
  lcmrx.c
  reload.c
  continuous.c
  drift.c
  daemon.c)
target_include_directories(axybd_core PUBLIC ${CMAKE_CURRENT_SOURCE_DIR})
target_link_libraries(axybd_core PUBLIC axyb axyb_formats axyb_lcmtypes axyb_auth axyb_drivers
                      PkgConfig::LCM PkgConfig::INIH PkgConfig::JANSSON Threads::Threads m)

add_executable(axybd main.c)
target_link_libraries(axybd PRIVATE axybd_core)

# The unit, configured for the build tree (tests/daemon reads it; systemd-analyze rates it) with
# this configuration's prefix; `cmake --install` configures it again for the prefix it installs
# to (cmake/AxybInstall.cmake), so `--prefix` and cpack get a unit that starts their axybd.
set(AXYB_BINDIR ${CMAKE_INSTALL_FULL_BINDIR})
set(AXYB_DOCDIR ${CMAKE_INSTALL_FULL_DOCDIR})
configure_file(axybd.service.in ${CMAKE_CURRENT_BINARY_DIR}/axybd.service @ONLY)

