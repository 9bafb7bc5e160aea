keepout_library(keepout_camera SOURCES camera_model.cc camera_yaml.cc opencv_storage.cc stereo_rig.cc
                PUBLIC Eigen3::Eigen keepout_common
                PRIVATE yaml-cpp opencv_core)
keepout_test(keepout_camera_test SOURCES test/camera_model_test.cc test/camera_yaml_test.cc
             LIBS keepout_camera opencv_core opencv_calib3d)
