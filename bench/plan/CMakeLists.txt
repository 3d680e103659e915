# Figures for issue 12: planned against random calibration poses, planning time, plan_next cost.
# Reaches into libaxyb/src for kin_design (the planner's kinematic Jacobian) to compute the
# model's predicted error and its lower bound with the kinematic parameters.
add_executable(bench_plan bench_plan.cpp)
target_include_directories(bench_plan PRIVATE ${PROJECT_SOURCE_DIR}/libaxyb/src)
target_link_libraries(bench_plan PRIVATE axyb axyb_study_sim Eigen3::Eigen)
