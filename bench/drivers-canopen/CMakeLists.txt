# CANopen driver figures: frames decoded/s, candump lines parsed/s, driver frames/s via socketpair.
add_executable(bench_canopen bench_canopen.c)
target_link_libraries(bench_canopen PRIVATE axyb_driver_canopen m)
