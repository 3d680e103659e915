# Time offset between the tracker and joint streams (issue 13): the library on simulated streams.
axyb_add_test(NAME test_timesync SOURCES test_timesync.c LIBS axyb m LABELS timesync TIMEOUT 300)
# axyb/streams.h: the timestamped CSVs and the "time_offset" JSON block.
axyb_add_test(NAME test_streams_formats SOURCES test_streams_formats.c
              LIBS axyb_formats axyb PkgConfig::JANSSON m LABELS timesync formats TIMEOUT 60)
# Step 0, the clock fit of the streams' stamps (de-jittering) and its fallback (~2.5 min under
# ASan + UBSan in Debug: 10 stream solves).
axyb_add_test(NAME test_clockfit SOURCES test_clockfit.c LIBS axyb m LABELS timesync TIMEOUT 600)
