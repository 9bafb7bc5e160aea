keepout_library(keepout_surface SOURCES grid_mesh.cc PUBLIC keepout_cloud)
keepout_test(keepout_surface_test SOURCES test/grid_mesh_test.cc
             LIBS keepout_surface keepout_constraint keepout_allocation_guard)
