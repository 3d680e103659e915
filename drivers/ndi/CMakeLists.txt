# NDI Combined API (Polaris / Aurora / Vega) over a serial line (termios).
# The framer, parser and formatter are shared with axyb-sim-ndi, the tests and the fuzzers.
add_library(axyb_driver_ndi STATIC ndi_crc.c ndi_lexer.c ndi_parse.c ndi_serial.c
                                   ndi_clock.c ndi_driver.c)
target_include_directories(axyb_driver_ndi PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}
                                                  ${CMAKE_CURRENT_SOURCE_DIR}/..)
target_link_libraries(axyb_driver_ndi PRIVATE m)
