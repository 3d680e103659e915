# Figures for issue 12's drift watch: stations to detect a bump, false alarms on a steady cell.
add_executable(bench_drift bench_drift.c)
target_link_libraries(bench_drift PRIVATE axyb axyb_simcell m)
