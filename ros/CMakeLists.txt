# The ROS 1 node (DESIGN §3): built only where ROS 1 is installed (scripts/install-deps.sh does).
# Debian packages ROS 1 with catkin-style CMake configs: they set <pkg>_INCLUDE_DIRS and
# <pkg>_LIBRARIES, no targets.
set(KEEPOUT_ROS_INCLUDE_DIRS "")
set(KEEPOUT_ROS_LIBRARIES "")
foreach(pkg ${keepout_ros_packages})
  list(APPEND KEEPOUT_ROS_INCLUDE_DIRS ${${pkg}_INCLUDE_DIRS})
  list(APPEND KEEPOUT_ROS_LIBRARIES ${${pkg}_LIBRARIES})
endforeach()
list(REMOVE_DUPLICATES KEEPOUT_ROS_INCLUDE_DIRS)
list(REMOVE_ITEM KEEPOUT_ROS_INCLUDE_DIRS /usr/include)  # already a system directory

# ROS 1's generated message headers use std::allocator<void>::rebind, which C++20 removed: every
# translation unit that includes a ROS header is C++17 (keepout's headers are kept C++17-clean).
function(keepout_ros17 target)
  set_target_properties(${target} PROPERTIES CXX_STANDARD 17)
endfunction()

# ROS-free: the node's configuration.
keepout_library(keepout_ros_config SOURCES node_config.cc
                PUBLIC keepout_console keepout_haptics keepout_stereo keepout_sim yaml-cpp)

# The node's logic and the message conversions, shared by keepout_node and `keepout replay`.
keepout_library(keepout_ros_core SOURCES ros_convert.cc node_core.cc replay.cc
                PUBLIC keepout_ros_config ${KEEPOUT_ROS_LIBRARIES})
target_include_directories(keepout_ros_core SYSTEM PUBLIC ${KEEPOUT_ROS_INCLUDE_DIRS})
keepout_ros17(keepout_ros_core)

if(KEEPOUT_FUZZ)
  return()  # the fuzz build needs only the configuration and the conversions
endif()

add_executable(keepout_node keepout_node.cc live_node.cc)
target_link_libraries(keepout_node PRIVATE keepout_ros_core keepout_render keepout_sim keepout_study
                      opencv_imgproc)
keepout_warnings(keepout_node)
keepout_ros17(keepout_node)

# The guard on the dVRK's PC: relays the wrench, zeroes the MTM when the stream stops.
add_executable(keepout_guard guard_main.cc)
target_link_libraries(keepout_guard PRIVATE keepout_ros_core)
keepout_warnings(keepout_guard)
keepout_ros17(keepout_guard)

# `keepout replay` runs this program (the keepout command links no ROS).
add_executable(keepout-replay replay_main.cc)
target_link_libraries(keepout-replay PRIVATE keepout_ros_core)
keepout_warnings(keepout-replay)
keepout_ros17(keepout-replay)

# The ROS package roslaunch resolves (`<node pkg="keepout" type="keepout_node">`): a package.xml,
# the node and the launch and config files, linked into build/ros_package/keepout. Put
# build/ros_package on ROS_PACKAGE_PATH.
set(pkg_dir ${PROJECT_BINARY_DIR}/ros_package/keepout)
file(MAKE_DIRECTORY ${pkg_dir})
configure_file(package.xml.in ${pkg_dir}/package.xml @ONLY)
file(CREATE_LINK ${CMAKE_CURRENT_SOURCE_DIR}/launch ${pkg_dir}/launch SYMBOLIC)
file(CREATE_LINK ${CMAKE_CURRENT_SOURCE_DIR}/config ${pkg_dir}/config SYMBOLIC)
add_custom_command(TARGET keepout_node POST_BUILD
                   COMMAND ${CMAKE_COMMAND} -E create_symlink $<TARGET_FILE:keepout_node>
                           ${pkg_dir}/keepout_node)
add_custom_command(TARGET keepout_guard POST_BUILD
                   COMMAND ${CMAKE_COMMAND} -E create_symlink $<TARGET_FILE:keepout_guard>
                           ${pkg_dir}/keepout_guard)

add_subdirectory(test)
