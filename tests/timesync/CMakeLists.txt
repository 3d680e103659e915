# Time offset between the tracker and joint streams (issue 13): the library on simulated streams.
axyb_add_test(NAME test_timesync SOURCES test_timesync.c LIBS axyb m LABELS timesync TIMEOUT 300)
