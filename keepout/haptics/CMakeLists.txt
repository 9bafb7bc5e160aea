keepout_library(keepout_haptics SOURCES pose_watchdog.cc haptic_controller.cc haptic_loop.cc
                PUBLIC keepout_constraint keepout_common Threads::Threads)
keepout_test(keepout_haptics_test SOURCES test/pose_watchdog_test.cc test/latest_value_slot_test.cc
                     test/haptic_controller_test.cc test/haptic_loop_test.cc
                     test/passivity_test.cc test/wrench_gate_test.cc
                     test/link_guard_test.cc
             LIBS keepout_haptics keepout_allocation_guard)
