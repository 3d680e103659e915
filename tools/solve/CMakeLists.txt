# axyb-solve: the offline solver CLI. Examples in examples/ (make-examples.py writes them),
# the built-in models (PUMA 560, UR5e, UR10e, Panda) as model files in models/.
add_executable(axyb-solve solve.c)
# --kinematics (issue 14).
target_sources(axyb-solve PRIVATE solve_kinematics.c)
# --streams (issue 13).
target_sources(axyb-solve PRIVATE solve_streams.c)
target_link_libraries(axyb-solve PRIVATE axyb_tool_common axyb_formats axyb m)
