keepout_library(keepout_common SOURCES atomic_file.cc contract.cc huge_page_allocator.cc parallel.cc read_limits.cc
                PUBLIC Threads::Threads)
keepout_test(keepout_common_test SOURCES test/atomic_file_test.cc test/bucket_sort_test.cc test/contract_test.cc test/huge_page_allocator_test.cc test/parallel_test.cc
                                          test/read_limits_test.cc
             LIBS keepout_common)

# Test-only: counts operator new, for tests that prove code allocates nothing.
add_library(keepout_allocation_guard STATIC test_utilities/allocation_guard.cc)
target_include_directories(keepout_allocation_guard PUBLIC ${PROJECT_SOURCE_DIR})
keepout_warnings(keepout_allocation_guard)
