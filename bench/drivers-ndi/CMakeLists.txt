# NDI driver figures: frames parsed per second (TX, BX); pty write -> emit callback latency.
add_executable(bench_ndi_parse bench_ndi_parse.c)
target_link_libraries(bench_ndi_parse PRIVATE axyb_driver_ndi)
add_executable(bench_ndi_latency bench_ndi_latency.c)
target_link_libraries(bench_ndi_latency PRIVATE axyb_drivers axyb_driver_ndi util)
