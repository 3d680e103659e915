# Figures for issue 12: planned against random calibration poses, planning time, plan_next cost.
add_executable(bench_plan bench_plan.cpp)
target_link_libraries(bench_plan PRIVATE axyb_study_sim)
