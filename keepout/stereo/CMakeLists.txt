keepout_library(keepout_stereo SOURCES stereo_depth.cc
                PUBLIC keepout_camera keepout_cloud opencv_core
                PRIVATE opencv_calib3d opencv_imgproc)
keepout_test(keepout_stereo_test SOURCES test/stereo_rig_test.cc test/stereo_depth_test.cc
             LIBS keepout_stereo keepout_fixtures opencv_imgcodecs opencv_imgproc opencv_calib3d)
