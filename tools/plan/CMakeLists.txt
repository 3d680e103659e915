# axyb-plan: which joint configurations to calibrate at (issue 12).
add_executable(axyb-plan plan.c)
target_link_libraries(axyb-plan PRIVATE axyb_tool_common axyb_formats axyb m)
