keepout_library(keepout_study SOURCES statistics.cc trial_table.cc protocol.cc study_analysis.cc box_plots.cc
                        gnuplot.cc cut_plot.cc
                PUBLIC keepout_common Eigen3::Eigen
                PRIVATE nlohmann_json::nlohmann_json)
keepout_test(keepout_study_test SOURCES test/statistics_test.cc test/study_analysis_test.cc
             LIBS keepout_study nlohmann_json::nlohmann_json)
