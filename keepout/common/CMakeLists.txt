keepout_library(keepout_common SOURCES atomic_file.cc)
keepout_test(keepout_common_test SOURCES test/atomic_file_test.cc LIBS keepout_common)
