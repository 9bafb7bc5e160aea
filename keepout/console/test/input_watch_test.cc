#include "keepout/console/input_watch.h"

#include <cmath>
#include <thread>

#include <gtest/gtest.h>

#include "keepout/common/error.h"

namespace keepout {
namespace {

TEST(InputWatchTest, AStreamIsSilentOnlyAfterTheThresholdWithoutAMessage) {
  InputWatch watch({"/MTMR/measured_cp", "/PSM1/measured_cp", "/stereo/points2"}, 2.0, 10.0);
  EXPECT_TRUE(watch.Silent(12.0).empty());  // 2 s exactly: not yet
  EXPECT_EQ(watch.Silent(12.5), (std::vector<std::string>{"/MTMR/measured_cp", "/PSM1/measured_cp",
                                                          "/stereo/points2"}));
  watch.Heard(0, 12.4);
  watch.Heard(2, 11.0);
  EXPECT_EQ(watch.Silent(12.5), (std::vector<std::string>{"/PSM1/measured_cp"}));
  EXPECT_EQ(watch.Silent(13.1), (std::vector<std::string>{"/PSM1/measured_cp", "/stereo/points2"}));
  EXPECT_EQ(watch.Describe(12.5),
            "silent for 2 s: /PSM1/measured_cp (check the topic's name and message type, and "
            "ROS_IP on both machines)");
  watch.Heard(1, 12.5);
  EXPECT_EQ(watch.Describe(12.6), "");
  watch.Heard(7, 99.0);  // not a stream: ignored
  EXPECT_THROW(InputWatch({"x"}, 0.0, 0.0), InputError);
  EXPECT_THROW(InputWatch({"x"}, NAN, 0.0), InputError);
}

// Heard() from several threads while another reads: no lock, no torn value (run under TSan).
TEST(InputWatchTest, HeardIsSafeBesideAReader) {
  InputWatch watch({"a", "b"}, 1.0, 0.0);
  std::thread writer([&] {
    for (int i = 0; i < 20000; ++i) watch.Heard(i % 2, 0.001 * i);
  });
  std::size_t silent = 0;
  for (int i = 0; i < 2000; ++i) silent += watch.Silent(25.0).size();
  writer.join();
  EXPECT_TRUE(watch.Silent(20.5).empty());  // both heard at 19.998 and 19.999
  // Every reading at 25 s finds both streams last heard before 24 s (the writer's times end at
  // 19.999 s), so each call names both: a torn or garbage time would drop one from the count.
  EXPECT_EQ(silent, 4000u);
}

}  // namespace
}  // namespace keepout
