# axyb-log2csv: an axyb-record log to the timestamped CSVs of axyb-solve --streams (issue 13).
add_executable(axyb-log2csv log2csv.c)
target_link_libraries(axyb-log2csv PRIVATE axyb_lcmtypes axyb)
