keepout_library(keepout_camera SOURCES camera_model.cc camera_yaml.cc opencv_storage.cc stereo_rig.cc
                        charuco.cc
                PUBLIC Eigen3::Eigen keepout_common
                PUBLIC opencv_core
                PRIVATE yaml-cpp opencv_aruco opencv_calib3d opencv_imgproc)
keepout_test(keepout_camera_test SOURCES test/camera_model_test.cc test/camera_yaml_test.cc
                     test/charuco_test.cc
             LIBS keepout_camera keepout_fixtures opencv_core opencv_calib3d opencv_imgproc)
