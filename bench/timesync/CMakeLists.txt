# Figures for issue 13: the time offset and the calibration from continuous motion on simulated
# streams (the simulator lives with the tests: tests/timesync/streamsim.h).
add_executable(bench_timesync bench_timesync.c)
target_include_directories(bench_timesync PRIVATE ${PROJECT_SOURCE_DIR}/tests/timesync)
target_link_libraries(bench_timesync PRIVATE axyb m)
