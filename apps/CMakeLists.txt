# The `keepout` command, installed in the build tree at build/bin/keepout.
add_executable(keepout keepout_main.cc select_command.cc closest_command.cc force_command.cc keep_out_input.cc csv_rows.cc demo_command.cc pipeline_command.cc
                       study_command.cc scene_task.cc trial_files.cc trial_overlay.cc progress.cc sibling_program.cc
                       stereo_command.cc calibrate_command.cc track_command.cc frames_command.cc
                       reconstruct_command.cc poisson_samples.cc image_file.cc protocol_command.cc)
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

# `keepout interactive` runs keepout-desk (apps/desk/), the virtual nephrectomy in a window: it
# links GLFW, OpenGL and Dear ImGui (Debian's libglfw3-dev, libgl-dev, libimgui-dev), which the
# keepout command itself does not. Without them it is not built, and `keepout interactive` says
# how to get it.
find_package(glfw3 3.3 CONFIG QUIET)
find_package(OpenGL QUIET)
find_library(KEEPOUT_IMGUI_LIBRARY imgui)
find_path(KEEPOUT_IMGUI_INCLUDE imgui.h PATH_SUFFIXES imgui)
find_library(KEEPOUT_STB_LIBRARY stb)  # Debian's libimgui.a leaves stb_truetype to libstb
add_library(keepout_desk_session STATIC desk/desk_session.cc desk/trial_thread.cc)
target_include_directories(keepout_desk_session PUBLIC ${PROJECT_SOURCE_DIR})
target_link_libraries(keepout_desk_session PUBLIC keepout_sim keepout_study Threads::Threads)
keepout_warnings(keepout_desk_session)
keepout_test(keepout_desk_session_test SOURCES test/desk_session_test.cc test/trial_thread_test.cc
                                     LIBS keepout_desk_session)
if(glfw3_FOUND AND OPENGL_FOUND AND KEEPOUT_IMGUI_LIBRARY AND KEEPOUT_IMGUI_INCLUDE AND
   KEEPOUT_STB_LIBRARY)
  add_executable(keepout-desk desk/desk_main.cc desk/desk_window.cc scene_task.cc)
  target_include_directories(keepout-desk PRIVATE ${PROJECT_SOURCE_DIR})
  target_include_directories(keepout-desk SYSTEM PRIVATE ${KEEPOUT_IMGUI_INCLUDE})
  target_link_libraries(keepout-desk PRIVATE keepout_desk_session keepout_render keepout_fixtures
                                             ${KEEPOUT_IMGUI_LIBRARY} ${KEEPOUT_STB_LIBRARY} glfw
                                             OpenGL::GL
                                             opencv_imgcodecs opencv_imgproc CLI11::CLI11)
  keepout_warnings(keepout-desk)
  add_executable(keepout-test-image-stats test/image_stats.cc)
  target_link_libraries(keepout-test-image-stats PRIVATE opencv_imgcodecs opencv_core)
  keepout_warnings(keepout-test-image-stats)
  # The headless replay of an input script; a real window under Xvfb driven by xdotool (it
  # skips without them, and under a sanitizer).
  foreach(mode headless window)
    add_test(NAME desk_${mode} COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/test/desk_test.sh ${mode}
                                       $<TARGET_FILE:keepout>
                                       $<TARGET_FILE:keepout-test-image-stats> ${KEEPOUT_SANITIZE})
    set_tests_properties(desk_${mode} PROPERTIES TIMEOUT 900 SKIP_RETURN_CODE 77)
  endforeach()
  message(STATUS "keepout interactive: on (keepout-desk: GLFW, OpenGL, Dear ImGui)")
else()
  message(STATUS "keepout interactive: off (needs libglfw3-dev, libgl-dev and libimgui-dev: "
                 "scripts/install-deps.sh dev installs them)")
endif()
