keepout_library(keepout_render SOURCES selection_view.cc triangle_raster.cc ar_overlay.cc
                PUBLIC keepout_camera keepout_cloud keepout_selection opencv_core
                PRIVATE opencv_imgproc opencv_imgcodecs)
keepout_test(keepout_render_test SOURCES test/selection_view_test.cc test/ar_overlay_test.cc test/triangle_raster_test.cc LIBS keepout_render opencv_imgcodecs)
