# Figures for issue 3: accuracy on the paper's study, and refinement timing.
add_executable(bench_accuracy bench_accuracy.c)
target_link_libraries(bench_accuracy PRIVATE axyb_study_sim)

add_executable(bench_refine bench_refine.c)
# refine.h: the private axyb_refine_from entry point, to time the refinement without the starts.
target_include_directories(bench_refine PRIVATE ${PROJECT_SOURCE_DIR}/libaxyb/src)
target_link_libraries(bench_refine PRIVATE axyb_study_sim)
