# The `keepout` command, installed in the build tree at build/bin/keepout.
add_executable(keepout keepout_main.cc select_command.cc closest_command.cc force_command.cc keep_out_input.cc csv_rows.cc demo_command.cc pipeline_command.cc
                       study_command.cc scene_task.cc trial_files.cc trial_overlay.cc progress.cc sibling_program.cc
                       stereo_command.cc calibrate_command.cc track_command.cc frames_command.cc
                       reconstruct_command.cc poisson_samples.cc image_file.cc)
target_include_directories(keepout PRIVATE ${PROJECT_SOURCE_DIR})
target_link_libraries(keepout PRIVATE keepout_selection keepout_pointer keepout_proximity keepout_haptics keepout_render keepout_sim keepout_fixtures keepout_stereo keepout_surface keepout_study keepout_tracking
                                      nlohmann_json::nlohmann_json
                                      opencv_imgcodecs opencv_imgproc opencv_calib3d
                                      CLI11::CLI11)
keepout_warnings(keepout)
# `keepout replay` runs keepout-replay (ros/), built beside this executable with ROS 1: the keepout
# command itself links no ROS.

# Renders board views with known intrinsics for the calibrate checks below.
add_executable(keepout-test-board-views test/board_views.cc)
target_link_libraries(keepout-test-board-views PRIVATE keepout_camera keepout_fixtures opencv_imgcodecs opencv_imgproc)
keepout_warnings(keepout-test-board-views)

# End-to-end checks of the command's contract (exit codes, outputs, JSON line).
add_test(NAME cli_contract COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/test/cli_test.sh $<TARGET_FILE:keepout>
                                   ${KEEPOUT_SHARED_DATA_DIR} $<TARGET_FILE:keepout-test-board-views>
                                   ${KEEPOUT_SANITIZE})
