keepout_library(keepout_pointer SOURCES master_workspace.cc lasso_pointer.cc
                PUBLIC keepout_selection)
keepout_test(keepout_pointer_test SOURCES test/lasso_pointer_test.cc LIBS keepout_pointer)
