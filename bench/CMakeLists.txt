# Benchmarks: keepout against the thesis's algorithms and peer libraries (PCL and VTK baselines
# join here, never in the library).
add_executable(keepout-bench-selection selection_bench.cc)
target_link_libraries(keepout-bench-selection PRIVATE keepout_selection keepout_sim benchmark::benchmark)
keepout_warnings(keepout-bench-selection)
