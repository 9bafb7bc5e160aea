# Benchmarks: keepout against the thesis's algorithms and peer libraries (PCL and VTK baselines
# join here, never in the library).
add_executable(keepout-bench-selection selection_bench.cc)
target_link_libraries(keepout-bench-selection PRIVATE keepout_selection keepout_sim benchmark::benchmark)
keepout_warnings(keepout-bench-selection)

add_executable(keepout-bench-haptics haptics_bench.cc)
target_link_libraries(keepout-bench-haptics PRIVATE keepout_haptics keepout_selection keepout_sim)
keepout_warnings(keepout-bench-haptics)

add_executable(keepout-bench-stereo stereo_bench.cc)
target_link_libraries(keepout-bench-stereo PRIVATE keepout_stereo keepout_sim opencv_calib3d)
keepout_warnings(keepout-bench-stereo)

# Closest points against VTK's locators. VTK is a bench-only dependency (scripts/install-deps.sh
# bench); without it this benchmark is not built. Name the components, or Debian's VTK looks for Qt.
find_package(VTK QUIET COMPONENTS CommonCore CommonDataModel)
if(VTK_FOUND)
  add_executable(keepout-bench-closest closest_bench.cc)
  target_link_libraries(keepout-bench-closest PRIVATE keepout_proximity ${VTK_LIBRARIES})
  vtk_module_autoinit(TARGETS keepout-bench-closest MODULES ${VTK_LIBRARIES})
  keepout_warnings(keepout-bench-closest)
else()
  message(STATUS "VTK not found: keepout-bench-closest is not built (scripts/install-deps.sh bench)")
endif()
