# axyb-sim-ndi: an NDI Combined API tracker on a pseudo-terminal, posing the simulated cell.
add_executable(axyb-sim-ndi sim_ndi.c)
target_link_libraries(axyb-sim-ndi PRIVATE axyb_simcell axyb_driver_ndi util m)
