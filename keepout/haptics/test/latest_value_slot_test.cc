#include "keepout/haptics/latest_value_slot.h"

#include <atomic>
#include <thread>

#include <gtest/gtest.h>

namespace keepout {
namespace {

struct Pose {
  std::uint64_t sequence;
  double x, y, z;
  std::uint64_t check;  // == sequence in every whole write
};

TEST(LatestValueSlotTest, ReadsWhatWasWritten) {
  LatestValueSlot<Pose> slot;
  Pose pose{};
  EXPECT_FALSE(slot.Read(&pose));
  slot.Write({7, 0.1, 0.2, 0.3, 7});
  ASSERT_TRUE(slot.Read(&pose));
  EXPECT_EQ(pose.sequence, 7u);
  EXPECT_EQ(pose.z, 0.3);
  slot.Write({8, 1, 2, 3, 8});
  ASSERT_TRUE(slot.Read(&pose));
  EXPECT_EQ(pose.sequence, 8u);
  EXPECT_EQ(slot.writes(), 2u);
}

// A writer and a reader at full speed: every read is a whole write (never torn) and never older
// than the previous read. Run it under `make test-tsan` too: there is no data race.
TEST(LatestValueSlotTest, NoTornOrStaleReadsUnderContention) {
  LatestValueSlot<Pose> slot;
  constexpr std::uint64_t kWrites = 200'000;
  std::atomic<bool> done{false};
  std::thread writer([&] {
    for (std::uint64_t i = 1; i <= kWrites; ++i) {
      const double v = static_cast<double>(i);
      slot.Write({i, v, 2 * v, 3 * v, i});
    }
    done.store(true);
  });
  std::uint64_t last = 0, reads = 0, failed = 0;
  while (!done.load()) {
    Pose pose{};
    if (!slot.Read(&pose)) {
      ++failed;
      continue;
    }
    ++reads;
    ASSERT_EQ(pose.check, pose.sequence);
    ASSERT_EQ(pose.y, 2 * pose.x);
    ASSERT_EQ(pose.z, 3 * pose.x);
    ASSERT_GE(pose.sequence, last);
    last = pose.sequence;
  }
  writer.join();
  Pose final{};
  ASSERT_TRUE(slot.Read(&final));
  EXPECT_EQ(final.sequence, kWrites);
  EXPECT_GT(reads, 0u);
}

}  // namespace
}  // namespace keepout
