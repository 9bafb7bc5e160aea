keepout_library(keepout_study SOURCES statistics.cc PUBLIC keepout_common)
keepout_test(keepout_study_test SOURCES test/statistics_test.cc LIBS keepout_study)
