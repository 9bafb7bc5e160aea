keepout_library(keepout_render SOURCES selection_view.cc triangle_raster.cc
                PUBLIC keepout_camera keepout_cloud keepout_selection opencv_core
                PRIVATE opencv_imgproc opencv_imgcodecs)
keepout_test(keepout_render_test SOURCES test/selection_view_test.cc LIBS keepout_render opencv_imgcodecs)
