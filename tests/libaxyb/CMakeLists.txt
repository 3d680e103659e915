# libaxyb unit tests: one cmocka program per module.
foreach(t transform fk check solve)
  if(EXISTS ${CMAKE_CURRENT_SOURCE_DIR}/test_${t}.c)
    axyb_add_test(NAME test_libaxyb_${t} SOURCES test_${t}.c LIBS axyb LABELS libaxyb TIMEOUT 120)
  endif()
endforeach()
# The built-in robot models against tables typed again in the test.
axyb_add_test(NAME test_libaxyb_models SOURCES test_models.c LIBS axyb LABELS libaxyb TIMEOUT 60)
# Drift watch (issue 12): the distributions, the station test's false-alarm rate, the side named.
axyb_add_test(NAME test_libaxyb_drift SOURCES test_drift.c LIBS axyb LABELS libaxyb TIMEOUT 60)
