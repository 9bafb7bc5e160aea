keepout_library(keepout_selection SOURCES lasso.cc lasso_json.cc lasso_raster.cc pnpoly.cc select_points.cc
                PUBLIC keepout_camera keepout_cloud Threads::Threads
                PRIVATE nlohmann_json::nlohmann_json)
keepout_test(keepout_selection_test
             SOURCES test/lasso_test.cc test/lasso_json_test.cc test/lasso_raster_test.cc
                     test/select_points_test.cc
             LIBS keepout_selection)
