keepout_library(keepout_tracking SOURCES area_tracker.cc rigid_motion.cc
                PUBLIC keepout_selection keepout_cloud opencv_core
                PRIVATE opencv_imgproc opencv_video opencv_calib3d)
keepout_test(keepout_tracking_test SOURCES test/area_tracker_test.cc test/rigid_motion_test.cc
             LIBS keepout_tracking opencv_imgproc)
