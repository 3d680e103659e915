# axybd tests (label "daemon"): unit tests of its modules, and tests of the real axybd binary
# over real LCM (udpm on loopback, ttl=0, a port of each test's own).
if(NOT TARGET axybd_core)
  return()
endif()

axyb_add_test(NAME daemon_config SOURCES test_config.c LIBS axybd_core LABELS daemon TIMEOUT 30)
axyb_add_test(NAME daemon_station SOURCES test_station.c LIBS axybd_core LABELS daemon TIMEOUT 60)
axyb_add_test(NAME daemon_store SOURCES test_store.c LIBS axybd_core LABELS daemon TIMEOUT 30)
