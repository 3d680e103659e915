# Continuous motion against stations over the same time (issue 13): delta, BASE/TOOL errors,
# solve time and axybd's CPU. Run: build/bench/continuous/bench_continuous [--seconds 60]
#   [--offset-ms 23] [--jitter-ms 1] [--tracker-hz 200] [--joints-hz 250] [--interval-s 10]
#   [--pair-spacing-ms 20] [--port 7861] [--only continuous|stations]
if(NOT TARGET axybd)
  return()
endif()
add_executable(bench_continuous bench_continuous.c)
target_link_libraries(bench_continuous PRIVATE axyb axyb_simcell axyb_lcmtypes PkgConfig::LCM m)
target_compile_definitions(bench_continuous PRIVATE AXYB_BINARY_DIR="${PROJECT_BINARY_DIR}")
add_dependencies(bench_continuous axybd axyb-sim-cell)
