# Pose planning (issue 12): plan.h against independent computations in the test, and the
# Monte-Carlo check that planned poses beat random ones.
axyb_add_test(NAME test_plan SOURCES test_plan.cpp LIBS axyb Eigen3::Eigen LABELS plan
              TIMEOUT 600)
