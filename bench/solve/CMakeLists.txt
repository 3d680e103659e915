# Solve time per method (figures, not a test): bench_solve prints a table in microseconds.
add_executable(bench_solve bench_solve.c)
target_link_libraries(bench_solve PRIVATE axyb)
