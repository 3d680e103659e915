# axybd tests (label "daemon"): unit tests of its modules, and tests of the real axybd binary
# over real LCM (udpm on loopback, ttl=0, a port of each test's own).
if(NOT TARGET axybd_core)
  return()
endif()

axyb_add_test(NAME daemon_config SOURCES test_config.c LIBS axybd_core LABELS daemon TIMEOUT 30)
axyb_add_test(NAME daemon_station SOURCES test_station.c LIBS axybd_core LABELS daemon TIMEOUT 60)
# Every station of the simulated cell's plan ends as a pair or a counted rejection.
axyb_add_test(NAME daemon_station_plan SOURCES test_station_plan.c LIBS axybd_core axyb_simcell
              LABELS daemon TIMEOUT 60)
# calibration.json's re-calibration note: restored at a start, dropped by a RESET (drift.c).
axyb_add_test(NAME daemon_drift_note SOURCES test_drift_note.c LIBS axybd_core LABELS daemon
              TIMEOUT 30)
axyb_add_test(NAME daemon_store SOURCES test_store.c LIBS axybd_core LABELS daemon TIMEOUT 30)
# The udpm input receiver against liblcm's sender: fragments, oversize, a full buffer.
axyb_add_test(NAME daemon_lcmrx SOURCES test_lcmrx.c LIBS axybd_core LABELS daemon TIMEOUT 30)
# [station] mode = continuous: the window's bounds, the worker (continuous.c).
axyb_add_test(NAME daemon_continuous SOURCES test_continuous.c LIBS axybd_core LABELS daemon
              TIMEOUT 60)
# The MAC module every signer and axybd share (lcmtypes/axyb_auth.h).
axyb_add_test(NAME daemon_auth SOURCES test_auth.c LIBS axyb_auth LABELS daemon TIMEOUT 30)
# [robot] model options: a URDF model_file with base_link/tip_link, length_unit.
axyb_add_test(NAME daemon_config_model SOURCES test_config_model.c LIBS axybd_core m
              LABELS daemon TIMEOUT 30)
# [guidance]: keys, the candidates file's FILE:LINE errors, the predicted std against solve.h's.
axyb_add_test(NAME daemon_guidance SOURCES test_guidance.c LIBS axybd_core m LABELS daemon
              TIMEOUT 60)

# The solve policy with [solve] kinematics (issue 14): threshold, result, fallback.
axyb_add_test(NAME daemon_policy_kinematics SOURCES test_policy_kinematics.c LIBS axybd_core m
              LABELS daemon TIMEOUT 30)

# The real binary over real LCM; each test has its own udpm port (78xx).
add_library(axybd_harness STATIC harness.c)
target_include_directories(axybd_harness PUBLIC ${CMAKE_CURRENT_SOURCE_DIR} ${CMOCKA_INCLUDE_DIR}
                                                 ${PROJECT_SOURCE_DIR}/tests)
target_compile_definitions(axybd_harness PRIVATE AXYB_BINARY_DIR="${PROJECT_BINARY_DIR}")
target_link_libraries(axybd_harness PUBLIC axyb axyb_lcmtypes axyb_auth PkgConfig::LCM ${CMOCKA_LIBRARY}
                      m)
foreach(t restart notify invalid flood stall status status_enospc commands model_file)
  axyb_add_test(NAME daemon_${t} SOURCES test_${t}.c LIBS axybd_harness axyb_formats
                LABELS daemon TIMEOUT 90)
  add_dependencies(daemon_${t} axybd)
endforeach()
# Needs to mount a tmpfs (root): exits 77 where it cannot, reported as skipped.
set_tests_properties(daemon_status_enospc PROPERTIES SKIP_RETURN_CODE 77)
add_dependencies(daemon_commands axyb-command)

# --check-config and the daemon's start-up refuse the same configs, with FILE:LINE.
axyb_add_test(NAME daemon_check_config SOURCES test_check_config.c LABELS daemon TIMEOUT 90)
add_dependencies(daemon_check_config axybd)

# The unreadable state directory: axybd dropped to nobody:nogroup (harness.c h_spawn_as).
axyb_add_test(NAME daemon_state_perm SOURCES test_state_perm.c LIBS axybd_harness axybd_core
              LABELS daemon TIMEOUT 60)
add_dependencies(daemon_state_perm axybd)
# Needs root (to drop axybd to nobody:nogroup): exits 77 without, reported as skipped.
set_tests_properties(daemon_state_perm PROPERTIES SKIP_RETURN_CODE 77)

axyb_add_test(NAME daemon_unit_security SOURCES test_unit_security.c LABELS daemon TIMEOUT 60)
target_compile_definitions(daemon_unit_security PRIVATE AXYB_UNIT_BINDIR="${CMAKE_INSTALL_FULL_BINDIR}")

# libFuzzer target over the config parser (clang, -DAXYB_FUZZ=ON); seeds in
# tests/fuzz/corpus/fuzz_config/.
axyb_add_fuzzer(NAME fuzz_config SOURCES fuzz_config.c LIBS axybd_core)
