# axybd's live guidance (issue 12): guidance_update's cost per pair, and the predicted tool-point
# error against the actual one (Monte Carlo), from the daemon's own modules.
# Run: build/bench/guidance/bench_guidance [--trials 200] [--model ur5e]
if(NOT TARGET axybd_core)
  return()
endif()
add_executable(bench_guidance bench_guidance.c)
target_link_libraries(bench_guidance PRIVATE axybd_core m)
