# axyb-solve, the real binary, spawned as a child process (tests/test_spawn.h). Two CTest
# entries from one program: test_cli (usage, errors, linear methods) and test_cli_refined
# (auto/ml, issue 3).
axyb_add_test(NAME test_cli SOURCES test_cli.c
              LIBS axyb_formats axyb PkgConfig::JANSSON m LABELS cli TIMEOUT 120)
target_compile_definitions(test_cli PRIVATE AXYB_SOLVE_BIN="$<TARGET_FILE:axyb-solve>")
add_dependencies(test_cli axyb-solve)
add_test(NAME test_cli_refined COMMAND test_cli refined)
set_tests_properties(test_cli_refined PROPERTIES TIMEOUT 120 LABELS cli
                     ENVIRONMENT "CMOCKA_MESSAGE_OUTPUT=stdout")
# axyb-predict, and axyb-solve's model options (URDF, --tip-link, --length-unit).
axyb_add_test(NAME test_predict SOURCES test_predict.c LIBS PkgConfig::JANSSON m LABELS cli
              TIMEOUT 120)
target_compile_definitions(test_predict PRIVATE AXYB_PREDICT_BIN="$<TARGET_FILE:axyb-predict>"
                                                AXYB_SOLVE_BIN="$<TARGET_FILE:axyb-solve>")
add_dependencies(test_predict axyb-predict axyb-solve)
# tools/common: the shared model loader and the calibrated-model writer on real files.
axyb_add_test(NAME test_model_args SOURCES test_model_args.c LIBS axyb_tool_common m LABELS cli
              TIMEOUT 60)
# axyb-solve --streams and axyb-log2csv (issue 13): the example streams, named errors, and a
# session published over real LCM, recorded by lcm-logger, converted and solved.
axyb_add_test(NAME test_cli_streams SOURCES test_streams.c
              LIBS axyb axyb_lcmtypes PkgConfig::JANSSON m LABELS cli timesync TIMEOUT 120)
target_include_directories(test_cli_streams PRIVATE ${PROJECT_SOURCE_DIR}/tests/timesync
                                                    ${PROJECT_SOURCE_DIR}/tests)
target_compile_definitions(test_cli_streams PRIVATE
  AXYB_SOLVE_BIN="$<TARGET_FILE:axyb-solve>" AXYB_LOG2CSV_BIN="$<TARGET_FILE:axyb-log2csv>"
  AXYB_EXAMPLES="${PROJECT_SOURCE_DIR}/tools/solve/examples" AXYB_DATA="${PROJECT_SOURCE_DIR}/tests/data")
add_dependencies(test_cli_streams axyb-solve axyb-log2csv)
