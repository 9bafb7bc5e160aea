keepout_library(keepout_constraint SOURCES force_law.cc velocity_estimator.cc point_set_volume.cc
                        passivity_controller.cc mesh_volume.cc placed_volume.cc union_volume.cc
                        keep_out_solid.cc surface_proxy.cc
                PUBLIC Eigen3::Eigen keepout_common keepout_proximity keepout_camera keepout_cloud)
keepout_test(keepout_constraint_test SOURCES test/force_law_test.cc test/point_set_volume_test.cc
                     test/passivity_controller_test.cc test/mesh_volume_test.cc
                     test/keep_out_solid_test.cc test/surface_proxy_test.cc
                     test/surface_volumes_test.cc test/placed_volume_test.cc
                     test/union_volume_test.cc
             LIBS keepout_constraint keepout_selection keepout_surface keepout_fixtures
                  keepout_allocation_guard)
