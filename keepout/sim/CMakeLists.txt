keepout_library(keepout_sim SOURCES synthetic_scene.cc synthetic_stereo.cc synthetic_board.cc
                        scripted_master.cc
                PUBLIC keepout_camera keepout_cloud keepout_pointer opencv_core
                PRIVATE opencv_imgproc)
keepout_test(keepout_sim_test SOURCES test/scripted_master_test.cc LIBS keepout_sim)
