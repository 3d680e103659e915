# axyb-sim-can: the simulated cell's joints as CANopen TPDOs (descriptor, candump log, SocketCAN).
add_executable(axyb-sim-can sim_can.c)
target_link_libraries(axyb-sim-can PRIVATE axyb_simcell axyb_driver_canopen)
