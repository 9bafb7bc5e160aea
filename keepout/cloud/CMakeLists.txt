keepout_library(keepout_cloud SOURCES point_cloud.cc
                PUBLIC Eigen3::Eigen keepout_common)
