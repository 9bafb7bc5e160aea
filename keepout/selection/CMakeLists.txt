keepout_library(keepout_selection SOURCES lasso.cc lasso_raster.cc pnpoly.cc select_points.cc
                PUBLIC keepout_camera keepout_cloud Threads::Threads)
keepout_test(keepout_selection_test
             SOURCES test/lasso_test.cc test/lasso_raster_test.cc test/select_points_test.cc
             LIBS keepout_selection)
