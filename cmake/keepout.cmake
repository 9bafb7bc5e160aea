# Helpers so that every target of ours gets the same warnings and layout.

function(keepout_warnings target)
  target_compile_options(${target} PRIVATE -Wall -Wextra -Werror -Wpedantic -Wshadow -Wconversion
                                           -Wno-sign-conversion
                                           # the hot loops use & on booleans on purpose
                                           $<$<CXX_COMPILER_ID:Clang>:-Wno-bitwise-instead-of-logical>)
endfunction()

# keepout_library(<name> SOURCES ... [PUBLIC deps...] [PRIVATE deps...])
# One static library per pipeline stage; PRIVATE dependencies keep the link graph honest.
function(keepout_library name)
  cmake_parse_arguments(ARG "" "" "SOURCES;PUBLIC;PRIVATE" ${ARGN})
  add_library(${name} STATIC ${ARG_SOURCES})
  target_include_directories(${name} PUBLIC ${PROJECT_SOURCE_DIR})
  target_link_libraries(${name} PUBLIC ${ARG_PUBLIC} PRIVATE ${ARG_PRIVATE})
  keepout_warnings(${name})
endfunction()

# keepout_test(<name> SOURCES ... LIBS ...): a GoogleTest binary registered with ctest.
function(keepout_test name)
  if(KEEPOUT_FUZZ)
    return()  # the fuzz build has no tests of its own: fuzz/ is its test
  endif()
  cmake_parse_arguments(ARG "" "" "SOURCES;LIBS" ${ARGN})
  add_executable(${name} ${ARG_SOURCES})
  set_target_properties(${name} PROPERTIES RUNTIME_OUTPUT_DIRECTORY ${PROJECT_BINARY_DIR}/tests)
  target_link_libraries(${name} PRIVATE ${ARG_LIBS} GTest::gmock GTest::gtest_main)
  target_compile_definitions(${name} PRIVATE KEEPOUT_SHARED_DATA_DIR="${KEEPOUT_SHARED_DATA_DIR}")
  keepout_warnings(${name})
  # Labelled by binary: `ctest -L` / `-LE` pick whole stages (make test-tsan leaves out the
  # single-threaded ones).
  gtest_discover_tests(${name} DISCOVERY_TIMEOUT 120 PROPERTIES LABELS ${name})
endfunction()
