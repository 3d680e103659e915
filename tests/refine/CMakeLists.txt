# ml/auto refinement (issue 3). test_lie reaches into libaxyb internals (se3.hpp, refine.hpp),
# test_refine uses the public API plus the private refine.h entry point.
axyb_add_test(NAME test_refine_lie SOURCES test_lie.cpp LIBS axyb Eigen3::Eigen LABELS refine
              TIMEOUT 60)
target_include_directories(test_refine_lie PRIVATE ${PROJECT_SOURCE_DIR}/libaxyb/src)

axyb_add_test(NAME test_refine SOURCES test_refine.c LIBS axyb LABELS refine TIMEOUT 120)
target_include_directories(test_refine PRIVATE ${PROJECT_SOURCE_DIR}/libaxyb/src)
