keepout_library(keepout_cloud SOURCES point_cloud.cc triangle_mesh.cc cloud_io.cc ply_io.cc pcd_io.cc mesh_io.cc
                PUBLIC Eigen3::Eigen keepout_common)
keepout_test(keepout_cloud_test SOURCES test/cloud_io_test.cc test/mesh_io_test.cc LIBS keepout_cloud)
