# The simulated cell every simulator shares (axyb-sim-cell here, axyb-sim-ndi, axyb-sim-can).
add_library(axyb_simcell STATIC simcell.c simcell_options.c)
target_include_directories(axyb_simcell PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}
                                               ${PROJECT_SOURCE_DIR}/drivers)
target_link_libraries(axyb_simcell PUBLIC axyb axyb_formats m)

add_executable(axyb-sim-cell sim_cell.c)
target_link_libraries(axyb-sim-cell PRIVATE axyb_simcell axyb_lcmtypes axyb_auth axyb_tool_common)
