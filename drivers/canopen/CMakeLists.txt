# CANopen joint encoders over SocketCAN (see canopen.h). Registered in drivers/registry.c.
add_library(axyb_driver_canopen STATIC
  canopen_decode.c
  canopen_assembler.c
  candump.c
  canopen_socket.c
  canopen_config.c
  canopen_driver.c)
# drivers/ for driver.h and sample.h; this folder for the module headers (tests, sim, bench).
target_include_directories(axyb_driver_canopen PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/..
                                                      ${CMAKE_CURRENT_SOURCE_DIR})
target_link_libraries(axyb_driver_canopen PUBLIC m)
