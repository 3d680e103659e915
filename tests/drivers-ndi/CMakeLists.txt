# NDI driver tests: framer/parser unit tests, and the driver, axyb-sim-ndi and axyb-bridge on
# real pseudo-terminals.
axyb_add_test(NAME test_ndi_parse SOURCES test_ndi_parse.c LIBS axyb_driver_ndi LABELS drivers
              TIMEOUT 60)
axyb_add_test(NAME test_ndi_driver SOURCES test_ndi_driver.c proc.c LIBS axyb_drivers axyb_simcell
              LABELS drivers TIMEOUT 180)
add_dependencies(test_ndi_driver axyb-sim-ndi)
axyb_add_test(NAME test_ndi_bridge SOURCES test_ndi_bridge.c proc.c
              LIBS axyb_lcmtypes axyb_auth PkgConfig::JANSSON m LABELS drivers TIMEOUT 120)
add_dependencies(test_ndi_bridge axyb-sim-ndi axyb-bridge)

# The daemon with an ndi tracker input (needs axybd and the system-test helpers).
if(TARGET axybd)
  axyb_add_test(NAME test_ndi_daemon
                SOURCES test_ndi_daemon.c proc.c ${PROJECT_SOURCE_DIR}/tests/system/syshelp.c
                LIBS axyb_simcell axyb_formats axyb_lcmtypes LABELS drivers TIMEOUT 120)
  target_include_directories(test_ndi_daemon PRIVATE ${PROJECT_SOURCE_DIR}/tests/system)
  add_dependencies(test_ndi_daemon axybd axyb-sim-ndi axyb-sim-cell)
endif()

# libFuzzer targets (-DAXYB_FUZZ=ON with clang): seeds in tests/fuzz/corpus/fuzz_ndi_{tx,bx}/.
axyb_add_fuzzer(NAME fuzz_ndi_tx SOURCES fuzz_ndi.c LIBS axyb_driver_ndi)
axyb_add_fuzzer(NAME fuzz_ndi_bx SOURCES fuzz_ndi.c LIBS axyb_driver_ndi)
if(AXYB_FUZZ)
  target_compile_definitions(fuzz_ndi_tx PRIVATE FUZZ_BINARY=0)
  target_compile_definitions(fuzz_ndi_bx PRIVATE FUZZ_BINARY=1)
endif()
