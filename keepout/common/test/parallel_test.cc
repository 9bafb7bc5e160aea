#include "keepout/common/parallel.h"

#include <atomic>
#include <stdexcept>
#include <vector>

#include <gtest/gtest.h>

namespace keepout {
namespace {

TEST(ParallelTest, EveryPartIsContiguousAndTheyCoverTheRangeOnce) {
  for (const int parts : {1, 2, 3, 7}) {
    for (const std::size_t count : {std::size_t{0}, std::size_t{1}, std::size_t{5},
                                    std::size_t{1000}}) {
      std::vector<std::atomic<int>> visits(count);
      std::vector<std::pair<std::size_t, std::size_t>> ranges(static_cast<std::size_t>(parts));
      ForEachPart(parts, count, [&](int part, std::size_t begin, std::size_t end) {
        ranges[static_cast<std::size_t>(part)] = {begin, end};
        for (std::size_t i = begin; i < end; ++i) ++visits[i];
      });
      std::size_t expected_begin = 0;
      for (const auto& [begin, end] : ranges) {  // in part order, back to back
        EXPECT_EQ(begin, expected_begin);
        EXPECT_LE(end - begin, count / static_cast<std::size_t>(parts) + 1);
        expected_begin = end;
      }
      EXPECT_EQ(expected_begin, count);
      for (const auto& v : visits) EXPECT_EQ(v.load(), 1);
    }
  }
}

TEST(ParallelTest, ParallelForVisitsEachIndexOnceWhateverTheThreadsAndChunks) {
  for (const int threads : {1, 2, 5}) {
    for (const std::size_t chunk : {std::size_t{1}, std::size_t{3}, std::size_t{64}}) {
      const std::size_t count = 1001;
      std::vector<std::atomic<int>> visits(count);
      ParallelFor(threads, count, chunk, [&](std::size_t i) { ++visits[i]; });
      for (const auto& v : visits) ASSERT_EQ(v.load(), 1) << threads << " " << chunk;
    }
  }
  int calls = 0;
  ParallelFor(4, 0, 8, [&](std::size_t) { ++calls; });
  EXPECT_EQ(calls, 0);
}

TEST(ParallelTest, TheFirstExceptionIsRethrownAfterEveryThreadHasStopped) {
  std::atomic<int> finished{0};
  EXPECT_THROW(ForEachPart(3, 30,
                           [&](int part, std::size_t, std::size_t) {
                             if (part == 1) throw std::runtime_error("part 1");
                             ++finished;
                           }),
               std::runtime_error);
  EXPECT_EQ(finished.load(), 2);  // the others ran to the end before the rethrow
  std::atomic<int> done{0};
  EXPECT_THROW(ParallelFor(2, 100, 1,
                           [&](std::size_t i) {
                             if (i == 10) throw std::invalid_argument("item 10");
                             ++done;
                           }),
               std::invalid_argument);
  EXPECT_LT(done.load(), 100);
}

TEST(ParallelTest, ThreadCountsComeFromTheMachineUnlessGiven) {
  EXPECT_GE(MachineThreads(), 1);
  EXPECT_EQ(ResolveThreads(0), MachineThreads());
  EXPECT_EQ(ResolveThreads(-3), MachineThreads());
  EXPECT_EQ(ResolveThreads(3), 3);
  EXPECT_EQ(ResolveThreads(100, 8), 8);
  EXPECT_EQ(ResolveThreads(5, 0), 1);
}

}  // namespace
}  // namespace keepout
