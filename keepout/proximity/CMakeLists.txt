keepout_library(keepout_proximity SOURCES closest_point.cc point_set_index.cc mesh_index.cc
                PUBLIC Eigen3::Eigen keepout_cloud keepout_common)
keepout_test(keepout_proximity_test SOURCES test/proximity_test.cc LIBS keepout_proximity keepout_allocation_guard)
