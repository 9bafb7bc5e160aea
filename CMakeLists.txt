cmake_minimum_required(VERSION 3.22)
project(keepout VERSION 0.1.0 LANGUAGES CXX)

set(CMAKE_CXX_STANDARD 20)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_CXX_EXTENSIONS OFF)
set(CMAKE_EXPORT_COMPILE_COMMANDS ON)
if(NOT CMAKE_BUILD_TYPE AND NOT CMAKE_CONFIGURATION_TYPES)
  set(CMAKE_BUILD_TYPE Release CACHE STRING "Build type" FORCE)
endif()

# KEEPOUT_SANITIZE: empty, "address" (ASan + UBSan) or "thread" (TSan).
set(KEEPOUT_SANITIZE "" CACHE STRING "Sanitizer build: address or thread")
if(KEEPOUT_SANITIZE STREQUAL "address")
  add_compile_options(-fsanitize=address,undefined -fno-sanitize-recover=undefined -fno-omit-frame-pointer)
  add_link_options(-fsanitize=address,undefined)
elseif(KEEPOUT_SANITIZE STREQUAL "thread")
  add_compile_options(-fsanitize=thread -fno-omit-frame-pointer)
  add_link_options(-fsanitize=thread)
elseif(NOT KEEPOUT_SANITIZE STREQUAL "")
  message(FATAL_ERROR "KEEPOUT_SANITIZE must be empty, address or thread, not '${KEEPOUT_SANITIZE}'")
endif()

# KEEPOUT_FUZZ: the libFuzzer build (`make fuzz`, clang only): every library gets coverage
# instrumentation with ASan + UBSan, and only the libraries and fuzz/ are built (no tests, apps
# or benchmarks).
option(KEEPOUT_FUZZ "Build the libFuzzer targets of fuzz/ (clang)" OFF)
if(KEEPOUT_FUZZ)
  if(NOT CMAKE_CXX_COMPILER_ID STREQUAL "Clang")
    message(FATAL_ERROR "KEEPOUT_FUZZ needs clang (CXX=clang++-14), not ${CMAKE_CXX_COMPILER_ID}")
  endif()
  if(NOT KEEPOUT_SANITIZE STREQUAL "")
    message(FATAL_ERROR "KEEPOUT_FUZZ brings its own sanitizers: leave KEEPOUT_SANITIZE empty")
  endif()
  add_compile_options(-fsanitize=fuzzer-no-link,address,undefined -fno-sanitize-recover=undefined
                      -fno-omit-frame-pointer)
  add_link_options(-fsanitize=address,undefined)
endif()

# KEEPOUT_DASSERT (keepout/common/contract.h) checks internal invariants in Debug, and in the
# sanitizer and fuzz builds too (RelWithDebInfo there defines NDEBUG).
if(NOT KEEPOUT_SANITIZE STREQUAL "" OR KEEPOUT_FUZZ)
  add_compile_definitions(KEEPOUT_DASSERT_ON=1)
endif()

set(CMAKE_RUNTIME_OUTPUT_DIRECTORY ${PROJECT_BINARY_DIR}/bin)

find_package(Threads REQUIRED)
find_package(Eigen3 3.3 REQUIRED NO_MODULE)
find_package(yaml-cpp REQUIRED)
find_package(nlohmann_json 3 REQUIRED)
find_package(CLI11 REQUIRED)
find_package(OpenCV 4 REQUIRED COMPONENTS core calib3d imgproc imgcodecs aruco video)
find_package(GTest REQUIRED)
find_package(benchmark REQUIRED)

include(cmake/keepout.cmake)
enable_testing()
include(GoogleTest)

# Where tests look for ../shared/data (they skip with a message when it is absent).
set(KEEPOUT_SHARED_DATA_DIR "${PROJECT_SOURCE_DIR}/../shared/data" CACHE PATH "Shared real data")

add_subdirectory(keepout)

# ROS 1 is optional (KEEPOUT_ROS): the library, the keepout command and their tests build and pass
# without it. On a first configure KEEPOUT_ROS is ON where ROS 1 is found and OFF otherwise;
# -DKEEPOUT_ROS=OFF leaves it out on a machine that has it (`make test-noros`), and
# -DKEEPOUT_ROS=ON insists on it. With it: keepout_node, keepout-replay (`keepout replay`) and
# their tests (ros/).
# ROS 1 comes as Debian's packages with catkin-style configs (no catkin needed). rosbag's config
# reaches ament (via pluginlib), which runs Python: it needs Debian's interpreter, which has
# ament_package, not whatever python3 comes first on PATH (a pyenv shim, say).
set(keepout_ros_packages roscpp rosbag geometry_msgs sensor_msgs std_msgs visualization_msgs)
if(NOT DEFINED KEEPOUT_ROS OR KEEPOUT_ROS)
  if(EXISTS /usr/bin/python3 AND NOT Python3_EXECUTABLE)
    set(Python3_EXECUTABLE /usr/bin/python3)
  endif()
  set(keepout_ros_found ON)
  set(keepout_ros_missing "")
  foreach(pkg ${keepout_ros_packages})
    find_package(${pkg} CONFIG QUIET)
    if(NOT ${pkg}_FOUND)
      set(keepout_ros_found OFF)
      list(APPEND keepout_ros_missing ${pkg})
    endif()
  endforeach()
  if(DEFINED KEEPOUT_ROS AND NOT keepout_ros_found)
    message(FATAL_ERROR "KEEPOUT_ROS is ON but ROS 1 is missing (${keepout_ros_missing}): run "
                        "scripts/install-deps.sh, or configure with -DKEEPOUT_ROS=OFF")
  endif()
  set(KEEPOUT_ROS ${keepout_ros_found} CACHE BOOL "Build the ROS 1 node and keepout replay")
endif()
if(KEEPOUT_ROS)
  message(STATUS "ROS 1: on (keepout_node, keepout-replay and their tests)")
  add_subdirectory(ros)
else()
  message(STATUS "ROS 1: off; keepout_node, `keepout replay` and the node tests are not built "
                 "(scripts/install-deps.sh installs ROS 1; then configure with -DKEEPOUT_ROS=ON)")
endif()

add_subdirectory(fuzz)
if(NOT KEEPOUT_FUZZ)
  add_subdirectory(apps)
  add_subdirectory(bench)
endif()
