#include "keepout/haptics/latest_value_slot.h"

#include <atomic>
#include <chrono>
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
  std::atomic<bool> done{false}, reading{false};
  std::thread writer([&] {
    while (!reading.load()) std::this_thread::yield();  // overlap with the reader for sure
    for (std::uint64_t i = 1; i <= kWrites; ++i) {
      const double v = static_cast<double>(i);
      slot.Write({i, v, 2 * v, 3 * v, i});
    }
    done.store(true);
  });
  std::uint64_t last = 0, reads = 0, failed = 0;
  reading.store(true);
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
  // No liveness claim here: a writer that never pauses can keep every bounded read attempt
  // overlapping a write, and the reader then reports failure instead of spinning (by design).
  (void)reads;
  (void)failed;
}

// A writer with gaps, far faster than the dVRK's 100 Hz: the reader does get the values.
TEST(LatestValueSlotTest, ReadsSucceedWhenTheWriterPauses) {
  LatestValueSlot<Pose> slot;
  std::atomic<bool> done{false};
  std::thread writer([&] {
    for (std::uint64_t i = 1; i <= 2000; ++i) {
      slot.Write({i, 0, 0, 0, i});
      std::this_thread::sleep_for(std::chrono::microseconds(50));
    }
    done.store(true);
  });
  std::uint64_t reads = 0;
  while (!done.load()) {
    Pose pose{};
    reads += slot.Read(&pose);
  }
  writer.join();
  EXPECT_GT(reads, 100u);
}

}  // namespace
}  // namespace keepout
