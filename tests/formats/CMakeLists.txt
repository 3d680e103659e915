# axyb_formats: pose files, robot model INI, calibration JSON; and the pose-file fuzzer.
axyb_add_test(NAME test_formats SOURCES test_formats.c
              LIBS axyb_formats axyb PkgConfig::JANSSON m LABELS formats TIMEOUT 60)
axyb_add_fuzzer(NAME fuzz_posefile SOURCES fuzz_posefile.c LIBS axyb_formats axyb)
