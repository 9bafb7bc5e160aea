keepout_library(keepout_sim SOURCES synthetic_scene.cc
                PUBLIC keepout_camera keepout_cloud)
