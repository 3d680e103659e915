# CANopen driver tests (label drivers). No AF_CAN in this kernel: frames travel through AF_UNIX
# datagram sockets and candump logs; the real-socket test skips itself when the family is missing.
axyb_add_test(NAME test_canopen_decode SOURCES test_canopen_decode.c
              LIBS axyb_driver_canopen LABELS drivers TIMEOUT 30)
axyb_add_test(NAME test_canopen_assembler SOURCES test_canopen_assembler.c
              LIBS axyb_driver_canopen LABELS drivers TIMEOUT 30)
axyb_add_test(NAME test_candump SOURCES test_candump.c
              LIBS axyb_driver_canopen LABELS drivers TIMEOUT 30)
axyb_add_test(NAME test_canopen_driver SOURCES test_canopen_driver.c
              LIBS axyb_drivers axyb_driver_canopen LABELS drivers TIMEOUT 60)
axyb_add_test(NAME test_canopen_socket SOURCES test_canopen_socket.c
              LIBS axyb_drivers axyb_driver_canopen LABELS drivers TIMEOUT 30)
set_tests_properties(test_canopen_socket PROPERTIES SKIP_RETURN_CODE 77)
# End to end with the simulator process (needs the simulated cell library).
if(TARGET axyb-sim-can)
  axyb_add_test(NAME test_canopen_sim SOURCES test_canopen_sim.c
                LIBS axyb_driver_canopen axyb_simcell LABELS drivers TIMEOUT 120)
  add_dependencies(test_canopen_sim axyb-sim-can)
endif()
# axyb-bridge canopen (the bridge is generic over the driver table).
if(TARGET axyb-sim-can AND TARGET axyb-bridge)
  axyb_add_test(NAME test_canopen_bridge SOURCES test_canopen_bridge.c
                LIBS axyb_simcell axyb_lcmtypes PkgConfig::JANSSON LABELS drivers TIMEOUT 120)
  add_dependencies(test_canopen_bridge axyb-sim-can axyb-bridge)
endif()
# libFuzzer targets (-DAXYB_FUZZ=ON under clang); seeds in tests/fuzz/corpus/<name>/.
axyb_add_fuzzer(NAME fuzz_candump SOURCES fuzz_candump.c LIBS axyb_driver_canopen)
axyb_add_fuzzer(NAME fuzz_canopen_frame SOURCES fuzz_canopen_frame.c LIBS axyb_driver_canopen)
