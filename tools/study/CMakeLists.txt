# The paper's Section IV reproduced (issue 3). study_sim is shared with bench/refine.
add_library(axyb_study_sim STATIC study_sim.c)
target_include_directories(axyb_study_sim PUBLIC ${CMAKE_CURRENT_SOURCE_DIR})
target_link_libraries(axyb_study_sim PUBLIC axyb m)

add_executable(axyb-study study.c)
target_link_libraries(axyb-study PRIVATE axyb_study_sim)
