# Solve time per method (figures, not a test): bench_solve prints a table in microseconds.
add_executable(bench_solve bench_solve.c)
target_link_libraries(bench_solve PRIVATE axyb)
# Stage by stage (reaches into libaxyb/src on purpose, see the file's head).
add_executable(bench_stages bench_stages.cpp)
target_include_directories(bench_stages PRIVATE ${PROJECT_SOURCE_DIR}/libaxyb/src)
target_link_libraries(bench_stages PRIVATE axyb Eigen3::Eigen)
