# The fuzzing harnesses (harness.h). Their regression test runs in every build; with
# -DKEEPOUT_FUZZ=ON (clang-14) each harness also becomes a libFuzzer binary, keepout_fuzz_<target>
# in build-fuzz/fuzz/, which `make fuzz` runs (scripts/fuzz.sh).
keepout_library(keepout_fuzz_harness SOURCES harness.cc seeds.cc ${PROJECT_SOURCE_DIR}/apps/csv_rows.cc
                PUBLIC keepout_camera keepout_cloud keepout_selection keepout_study keepout_sim)
set(fuzz_targets clouds:Clouds meshes:Meshes camera_yaml:CameraYaml stereo_yaml:StereoYaml
                 lasso_json:LassoJson csv:Csv desk_input:DeskInput)
if(TARGET keepout_ros_core)
  keepout_library(keepout_fuzz_ros_harness SOURCES ros_harness.cc PUBLIC keepout_ros_core)
  keepout_ros17(keepout_fuzz_ros_harness)
  target_compile_definitions(keepout_fuzz_harness PRIVATE KEEPOUT_FUZZ_HAVE_ROS)
  target_link_libraries(keepout_fuzz_harness PUBLIC keepout_fuzz_ros_harness)
  list(APPEND fuzz_targets node_config:NodeConfig ros_messages:RosMessages)
endif()

keepout_test(keepout_fuzz_regressions_test SOURCES test/fuzz_regressions_test.cc
             LIBS keepout_fuzz_harness)
if(TARGET keepout_fuzz_regressions_test)
  target_compile_definitions(keepout_fuzz_regressions_test
                             PRIVATE KEEPOUT_FUZZ_DIR="${CMAKE_CURRENT_SOURCE_DIR}")
endif()

if(KEEPOUT_FUZZ)
  foreach(pair ${fuzz_targets})
    string(REPLACE ":" ";" pair ${pair})
    list(GET pair 0 name)
    list(GET pair 1 function)
    add_executable(keepout_fuzz_${name} fuzz_target.cc)
    target_compile_definitions(keepout_fuzz_${name}
                               PRIVATE KEEPOUT_FUZZ_HARNESS=keepout::fuzz::${function})
    target_link_libraries(keepout_fuzz_${name} PRIVATE keepout_fuzz_harness)
    target_link_options(keepout_fuzz_${name} PRIVATE -fsanitize=fuzzer)
    set_target_properties(keepout_fuzz_${name} PROPERTIES RUNTIME_OUTPUT_DIRECTORY
                                                          ${PROJECT_BINARY_DIR}/fuzz)
    keepout_warnings(keepout_fuzz_${name})
  endforeach()
  add_executable(keepout_fuzz_seeds write_seeds.cc)
  target_link_libraries(keepout_fuzz_seeds PRIVATE keepout_fuzz_harness)
  set_target_properties(keepout_fuzz_seeds PROPERTIES RUNTIME_OUTPUT_DIRECTORY
                                                      ${PROJECT_BINARY_DIR}/fuzz)
  keepout_warnings(keepout_fuzz_seeds)
endif()
