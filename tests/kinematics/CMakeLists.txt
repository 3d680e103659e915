# Kinematic calibration (issue 14): public API against an independent reference in the test.
# ~1 s optimised; the Debug ASan/UBSan build takes minutes (unoptimised Eigen, 200 Monte Carlo
# calibrations), hence the timeout.
axyb_add_test(NAME test_kinematics SOURCES test_kinematics.cpp LIBS axyb Eigen3::Eigen
              LABELS kinematics TIMEOUT 900)

# axyb-solve --kinematics, the real binary on the example files and on poses of a perturbed
# tests/models/ur5e_like.urdf (--write-model out.urdf read back).
axyb_add_test(NAME test_cli_kinematics SOURCES test_cli_kinematics.c
              LIBS axyb_formats axyb PkgConfig::JANSSON m LABELS kinematics cli TIMEOUT 120)
target_compile_definitions(test_cli_kinematics PRIVATE AXYB_SOLVE_BIN="$<TARGET_FILE:axyb-solve>")
add_dependencies(test_cli_kinematics axyb-solve)
