# Benchmarks: keepout against the thesis's algorithms and peer libraries (PCL and VTK baselines
# join here, never in the library).
add_executable(keepout-bench-selection selection_bench.cc)
target_link_libraries(keepout-bench-selection PRIVATE keepout_selection keepout_fixtures benchmark::benchmark)
keepout_warnings(keepout-bench-selection)

add_executable(keepout-bench-haptics haptics_bench.cc)
target_link_libraries(keepout-bench-haptics PRIVATE keepout_haptics keepout_selection keepout_fixtures
                      keepout_console keepout_sim)
keepout_warnings(keepout-bench-haptics)

add_executable(keepout-bench-stereo stereo_bench.cc)
target_link_libraries(keepout-bench-stereo PRIVATE keepout_stereo keepout_fixtures opencv_calib3d)
keepout_warnings(keepout-bench-stereo)

# Closest points against VTK's locators. VTK is a bench-only dependency (scripts/install-deps.sh
# bench); without it this benchmark is not built. Name the components, or Debian's VTK looks for Qt.
# With PCL's dependencies installed, Debian's VTK config also declares its MPI module, whose
# link interface names MPI::MPI_C: find MPI first (quietly; absent MPI is fine).
enable_language(C)
find_package(MPI QUIET COMPONENTS C)
find_package(VTK QUIET COMPONENTS CommonCore CommonDataModel)
if(VTK_FOUND)
  add_executable(keepout-bench-closest closest_bench.cc)
  target_link_libraries(keepout-bench-closest PRIVATE keepout_proximity ${VTK_LIBRARIES})
  vtk_module_autoinit(TARGETS keepout-bench-closest MODULES ${VTK_LIBRARIES})
  keepout_warnings(keepout-bench-closest)
  # CGAL's k-d tree and AABB tree as peers (header-only; bench only). Without it, the benchmark
  # says so and measures the others.
  find_package(CGAL QUIET)
  if(CGAL_FOUND)
    target_link_libraries(keepout-bench-closest PRIVATE CGAL::CGAL)
    target_compile_definitions(keepout-bench-closest PRIVATE KEEPOUT_BENCH_CGAL)
  else()
    message(STATUS "CGAL not found: keepout-bench-closest runs without its peers (scripts/install-deps.sh bench)")
  endif()
else()
  message(STATUS "VTK not found: keepout-bench-closest is not built (scripts/install-deps.sh bench)")
endif()

# Surface reconstruction against PCL's Poisson and OrganizedFastMesh (the thesis's library).
# PCL is a bench-only dependency (scripts/install-deps.sh bench).
find_package(PCL 1.13 QUIET COMPONENTS common surface)
if(PCL_FOUND)
  add_executable(keepout-bench-surface surface_bench.cc)
  target_include_directories(keepout-bench-surface SYSTEM PRIVATE ${PCL_INCLUDE_DIRS})
  target_link_libraries(keepout-bench-surface PRIVATE keepout_surface keepout_proximity ${PCL_LIBRARIES})
  target_compile_definitions(keepout-bench-surface PRIVATE KEEPOUT_SHARED_DATA_DIR="${KEEPOUT_SHARED_DATA_DIR}")
  keepout_warnings(keepout-bench-surface)
  # The reference test: keepout's Poisson against PCL's on the same points. Not in the sanitizer
  # builds (PCL is not instrumented, and its threads are invisible to TSan).
  if(KEEPOUT_SANITIZE STREQUAL "")
    keepout_test(keepout_poisson_reference_test SOURCES test/poisson_reference_test.cc
                 LIBS keepout_surface keepout_proximity ${PCL_LIBRARIES})
    target_include_directories(keepout_poisson_reference_test SYSTEM PRIVATE ${PCL_INCLUDE_DIRS})
  endif()
else()
  message(STATUS "PCL not found: keepout-bench-surface is not built (scripts/install-deps.sh bench)")
endif()
