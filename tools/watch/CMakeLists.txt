# axyb-watch: a calibration's errors against the simulated cell's truth, as axybd publishes them.
add_executable(axyb-watch watch.c)
target_link_libraries(axyb-watch PRIVATE axyb_simcell axyb_lcmtypes)
