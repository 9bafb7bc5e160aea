keepout_library(keepout_sim SOURCES scripted_master.cc nephrectomy_scene.cc site_map.cc virtual_endoscope.cc
                        tissue_motion.cc
                        trial_metrics.cc simulated_surgeon.cc nephrectomy_trial.cc desk_trial.cc desk_input.cc trial_scorer.cc console_task.cc
                PUBLIC keepout_camera keepout_cloud keepout_pointer keepout_constraint keepout_render
                       keepout_selection keepout_haptics keepout_stereo keepout_console
                       opencv_core
                PRIVATE opencv_imgproc)
keepout_test(keepout_sim_test SOURCES test/scripted_master_test.cc test/nephrectomy_scene_test.cc
                      test/area_tracking_test.cc test/live_follow_test.cc
                      test/tissue_motion_test.cc
                      test/nephrectomy_trial_test.cc test/desk_trial_test.cc test/desk_input_test.cc
                      test/console_task_test.cc
             LIBS keepout_sim keepout_fixtures keepout_tracking)
# Under a sanitizer the longest trial test is skipped (it is single-threaded; the plain build runs it).
if(NOT TARGET keepout_sim_test)  # the fuzz build has no tests
elseif(KEEPOUT_SANITIZE STREQUAL "")
  target_compile_definitions(keepout_sim_test PRIVATE KEEPOUT_SANITIZER_BUILD=false)
else()
  target_compile_definitions(keepout_sim_test PRIVATE KEEPOUT_SANITIZER_BUILD=true)
endif()
