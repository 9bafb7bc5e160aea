keepout_library(keepout_surface SOURCES grid_mesh.cc poisson.cc PUBLIC keepout_cloud
                PRIVATE keepout_proximity)
keepout_test(keepout_surface_test SOURCES test/grid_mesh_test.cc test/poisson_test.cc
             LIBS keepout_surface keepout_fixtures keepout_allocation_guard)
