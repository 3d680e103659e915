# Pose planning (issue 12): plan.h against independent computations in the test, and the
# Monte-Carlo check that planned poses beat random ones.
axyb_add_test(NAME test_plan SOURCES test_plan.cpp LIBS axyb Eigen3::Eigen LABELS plan
              TIMEOUT 600)
# axyb-plan, the real binary on temporary files. The budget is the sanitizer (Debug) build's:
# there each 2000-candidate plan takes ~40 s on a loaded machine (sampled_pool runs three).
if(AXYB_BUILD_TOOLS)
  axyb_add_test(NAME test_cli_plan SOURCES test_cli_plan.c LIBS m LABELS plan cli TIMEOUT 400)
  target_compile_definitions(test_cli_plan PRIVATE AXYB_PLAN_BIN="$<TARGET_FILE:axyb-plan>")
  add_dependencies(test_cli_plan axyb-plan)
endif()
