# The node's message conversions and configuration, without a ROS master.
keepout_test(keepout_ros_unit_test SOURCES ros_convert_test.cc node_config_test.cc
             LIBS keepout_ros_core)
keepout_ros17(keepout_ros_unit_test)
target_compile_definitions(keepout_ros_unit_test PRIVATE
                           KEEPOUT_ROS_CONFIG_DIR="${PROJECT_SOURCE_DIR}/ros/config")

# The node against a fake dVRK through a real rosmaster (each test starts its own on a free port).
add_library(keepout_ros_harness STATIC ros_harness.cc)
target_include_directories(keepout_ros_harness PUBLIC ${PROJECT_SOURCE_DIR})
target_link_libraries(keepout_ros_harness PUBLIC keepout_ros_core keepout_pointer keepout_fixtures
                      keepout_sim keepout_study)
target_compile_definitions(keepout_ros_harness PRIVATE
                           KEEPOUT_NODE_BINARY="$<TARGET_FILE:keepout_node>"
                           KEEPOUT_GUARD_BINARY="$<TARGET_FILE:keepout_guard>"
                           KEEPOUT_BINARY="${PROJECT_BINARY_DIR}/bin/keepout"
                           KEEPOUT_ROS_CONFIG_DIR="${PROJECT_SOURCE_DIR}/ros/config"
                           KEEPOUT_ROS_PACKAGE_DIR="${PROJECT_BINARY_DIR}/ros_package")
keepout_warnings(keepout_ros_harness)
keepout_ros17(keepout_ros_harness)

# A test of the node through a real rosmaster: timing is part of what it checks, so it runs alone
# (RUN_SERIAL), and KEEPOUT_TSAN_BUILD says whether ThreadSanitizer slows every process down.
function(keepout_ros_world_test target source gtest_library)
  add_executable(${target} ${source})
  set_target_properties(${target} PROPERTIES RUNTIME_OUTPUT_DIRECTORY ${PROJECT_BINARY_DIR}/tests)
  target_link_libraries(${target} PRIVATE keepout_ros_harness ${gtest_library})
  keepout_warnings(${target})
  keepout_ros17(${target})
  if(KEEPOUT_SANITIZE STREQUAL "thread")
    target_compile_definitions(${target} PRIVATE KEEPOUT_TSAN_BUILD=true)
  else()
    target_compile_definitions(${target} PRIVATE KEEPOUT_TSAN_BUILD=false)
  endif()
  gtest_discover_tests(${target} DISCOVERY_TIMEOUT 60 PROPERTIES RUN_SERIAL TRUE TIMEOUT 300
                       LABELS ${target})
endfunction()

keepout_ros_world_test(keepout_node_test keepout_node_test.cc GTest::gtest_main)
if(KEEPOUT_SANITIZE STREQUAL "")
  target_compile_definitions(keepout_node_test PRIVATE KEEPOUT_SANITIZER_BUILD=false)
else()
  target_compile_definitions(keepout_node_test PRIVATE KEEPOUT_SANITIZER_BUILD=true)
endif()
add_dependencies(keepout_node_test keepout_node keepout_guard keepout keepout-replay)

# Two hosts as two network namespaces (root only; it skips otherwise): a link cut between the
# dVRK's PC and keepout's, and the guard that zeroes the MTM.
keepout_ros_world_test(keepout_two_hosts_test two_hosts_test.cc GTest::gtest)
add_dependencies(keepout_two_hosts_test keepout_node keepout_guard)

# `keepout replay` on a bag written with known stamps, against the console and the controller
# run directly on the same samples (no rosmaster, no timing: it may run beside other tests).
keepout_test(keepout_replay_test SOURCES replay_test.cc LIBS keepout_ros_harness)
keepout_ros17(keepout_replay_test)
add_dependencies(keepout_replay_test keepout keepout-replay)

# Not a test: `keepout bench ros` (pose in -> wrench out latency against a bare roscpp echo).
add_executable(keepout-bench-ros latency_bench.cc)
set_target_properties(keepout-bench-ros PROPERTIES RUNTIME_OUTPUT_DIRECTORY ${PROJECT_BINARY_DIR}/bin)
target_link_libraries(keepout-bench-ros PRIVATE keepout_ros_harness)
keepout_warnings(keepout-bench-ros)
keepout_ros17(keepout-bench-ros)
add_dependencies(keepout-bench-ros keepout_node)
