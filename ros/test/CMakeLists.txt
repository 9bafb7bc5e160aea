# The node's message conversions and configuration, without a ROS master.
keepout_test(keepout_ros_unit_test SOURCES ros_convert_test.cc node_config_test.cc
             LIBS keepout_ros_core)
keepout_ros17(keepout_ros_unit_test)
target_compile_definitions(keepout_ros_unit_test PRIVATE
                           KEEPOUT_ROS_CONFIG_DIR="${PROJECT_SOURCE_DIR}/ros/config")

# The node against a fake dVRK through a real rosmaster (each test starts its own on a free port).
add_library(keepout_ros_harness STATIC ros_harness.cc)
target_include_directories(keepout_ros_harness PUBLIC ${PROJECT_SOURCE_DIR})
target_link_libraries(keepout_ros_harness PUBLIC keepout_ros_core keepout_pointer keepout_fixtures)
target_compile_definitions(keepout_ros_harness PRIVATE
                           KEEPOUT_NODE_BINARY="$<TARGET_FILE:keepout_node>"
                           KEEPOUT_GUARD_BINARY="$<TARGET_FILE:keepout_guard>"
                           KEEPOUT_BINARY="${PROJECT_BINARY_DIR}/bin/keepout"
                           KEEPOUT_ROS_CONFIG_DIR="${PROJECT_SOURCE_DIR}/ros/config"
                           KEEPOUT_ROS_PACKAGE_DIR="${PROJECT_BINARY_DIR}/ros_package")
keepout_warnings(keepout_ros_harness)
keepout_ros17(keepout_ros_harness)

add_executable(keepout_node_test keepout_node_test.cc)
set_target_properties(keepout_node_test PROPERTIES RUNTIME_OUTPUT_DIRECTORY ${PROJECT_BINARY_DIR}/tests)
target_link_libraries(keepout_node_test PRIVATE keepout_ros_harness GTest::gtest_main)
keepout_warnings(keepout_node_test)
keepout_ros17(keepout_node_test)
if(KEEPOUT_SANITIZE STREQUAL "thread")
  target_compile_definitions(keepout_node_test PRIVATE KEEPOUT_TSAN_BUILD=true)
else()
  target_compile_definitions(keepout_node_test PRIVATE KEEPOUT_TSAN_BUILD=false)
endif()
if(KEEPOUT_SANITIZE STREQUAL "")
  target_compile_definitions(keepout_node_test PRIVATE KEEPOUT_SANITIZER_BUILD=false)
else()
  target_compile_definitions(keepout_node_test PRIVATE KEEPOUT_SANITIZER_BUILD=true)
endif()
add_dependencies(keepout_node_test keepout_node keepout_guard keepout keepout-replay)
# Timing is part of what these tests check: they run alone (RUN_SERIAL), not beside other tests.
gtest_discover_tests(keepout_node_test DISCOVERY_TIMEOUT 60 PROPERTIES RUN_SERIAL TRUE TIMEOUT 300)

# Two hosts as two network namespaces (root only; it skips otherwise): a link cut between the
# dVRK's PC and keepout's, and the guard that zeroes the MTM.
add_executable(keepout_two_hosts_test two_hosts_test.cc)
set_target_properties(keepout_two_hosts_test PROPERTIES RUNTIME_OUTPUT_DIRECTORY ${PROJECT_BINARY_DIR}/tests)
target_link_libraries(keepout_two_hosts_test PRIVATE keepout_ros_harness GTest::gtest)
keepout_warnings(keepout_two_hosts_test)
keepout_ros17(keepout_two_hosts_test)
if(KEEPOUT_SANITIZE STREQUAL "thread")
  target_compile_definitions(keepout_two_hosts_test PRIVATE KEEPOUT_TSAN_BUILD=true)
else()
  target_compile_definitions(keepout_two_hosts_test PRIVATE KEEPOUT_TSAN_BUILD=false)
endif()
add_dependencies(keepout_two_hosts_test keepout_node keepout_guard)
gtest_discover_tests(keepout_two_hosts_test DISCOVERY_TIMEOUT 60 PROPERTIES RUN_SERIAL TRUE TIMEOUT 300)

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
