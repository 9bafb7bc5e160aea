keepout_library(keepout_console SOURCES console_session.cc live_console.cc input_watch.cc
                PUBLIC keepout_pointer keepout_selection keepout_constraint keepout_camera
                       keepout_cloud keepout_haptics keepout_stereo keepout_tracking
                PRIVATE opencv_imgproc)
keepout_test(keepout_console_test SOURCES test/console_session_test.cc test/live_console_test.cc
                     test/input_watch_test.cc
             LIBS keepout_console)
