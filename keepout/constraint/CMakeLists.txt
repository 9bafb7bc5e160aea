keepout_library(keepout_constraint SOURCES force_law.cc velocity_estimator.cc
                PUBLIC Eigen3::Eigen keepout_common)
keepout_test(keepout_constraint_test SOURCES test/force_law_test.cc
             LIBS keepout_constraint keepout_allocation_guard)
