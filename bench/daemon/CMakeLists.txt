# axybd figures: CPU at 1 kHz + 1 kHz, station-to-calibration latency, throughput, peak RSS.
# Run: build/bench/daemon/bench_daemon [--seconds 20] [--port 7851] [--batch-ms MS] [--bare]
#      [--cpu-only] [--recv-buf BYTES] [--key-file F]   (see the comment at the top of bench_daemon.c)
if(NOT TARGET axybd)
  return()
endif()
add_executable(bench_daemon bench_daemon.c)
target_link_libraries(bench_daemon PRIVATE axyb axyb_lcmtypes axyb_auth PkgConfig::LCM m)
target_compile_definitions(bench_daemon PRIVATE AXYB_BINARY_DIR="${PROJECT_BINARY_DIR}")
add_dependencies(bench_daemon axybd)

# Peak RSS of axybd under a flood of large messages, its loop stalled or not.
# Run: build/bench/daemon/bench_flood [--size BYTES] [--seconds S] [--stall-ms MS] [--channels 1|2]
add_executable(bench_flood bench_flood.c)
target_link_libraries(bench_flood PRIVATE axyb_lcmtypes PkgConfig::LCM)
target_compile_definitions(bench_flood PRIVATE AXYB_BINARY_DIR="${PROJECT_BINARY_DIR}")
add_dependencies(bench_flood axybd)

# axybd's solve with [solve] kinematics = true (policy_run in process): time at m pairs, accuracy.
# Run: build/bench/daemon/bench_kinematic_policy [--trials N] [m ...]   (default 40 100)
add_executable(bench_kinematic_policy bench_kinematic_policy.c)
target_link_libraries(bench_kinematic_policy PRIVATE axybd_core m)
