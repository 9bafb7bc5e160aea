#include "keepout/common/huge_page_allocator.h"

#include <atomic>
#include <cstdint>
#include <numeric>
#include <thread>
#include <vector>

#include <gtest/gtest.h>

namespace keepout {
namespace {

TEST(HugePageAllocatorTest, LargeBlocksAreAlignedToAHugePageAndHoldTheirValues) {
  // 3 MiB of doubles: one block past the threshold (whether the kernel backs it with huge pages
  // is its choice; the bench measures that, a test cannot rely on it).
  std::vector<double, HugePageAllocator<double>> big(3 << 17);
  EXPECT_EQ(reinterpret_cast<std::uintptr_t>(big.data()) % HugePageAllocator<double>::kHugePage,
            0u);
  std::iota(big.begin(), big.end(), 0.0);
  big.push_back(-1);  // grows: a new block, the values copied over
  EXPECT_EQ(reinterpret_cast<std::uintptr_t>(big.data()) % HugePageAllocator<double>::kHugePage,
            0u);
  for (std::size_t i = 0; i + 1 < big.size(); ++i) ASSERT_EQ(big[i], static_cast<double>(i));
  EXPECT_EQ(big.back(), -1);
}

TEST(HugePageAllocatorTest, SmallBlocksComeFromOperatorNew) {
  std::vector<int, HugePageAllocator<int>> small(10, 7);
  EXPECT_EQ(std::accumulate(small.begin(), small.end(), 0), 70);
  small.clear();
  small.shrink_to_fit();
  EXPECT_TRUE(small.empty());
}

TEST(HugePageAllocatorTest, AnImpossibleSizeThrowsInsteadOfWrapping) {
  HugePageAllocator<double> allocator;
  EXPECT_THROW(static_cast<void>(allocator.allocate(static_cast<std::size_t>(-1) / 4)),
               std::bad_array_new_length);
  // Within a huge page of the largest size_t: rounding it up to whole pages would wrap.
  EXPECT_THROW(static_cast<void>(allocator.allocate(static_cast<std::size_t>(-1) / 8)),
               std::bad_alloc);
}

TEST(HugePageAllocatorTest, BlockSizesAreWholeHugePagesAtMostAQuarterOver) {
  using huge_page_internal::BlockBytes;
  constexpr std::size_t kPage = HugePageAllocator<char>::kHugePage;
  std::size_t last = 0;
  for (std::size_t bytes = kPage; bytes < (std::size_t{3} << 30); bytes += bytes / 7 + 12345) {
    const std::size_t block = BlockBytes(bytes);
    EXPECT_EQ(block % kPage, 0u) << bytes;
    EXPECT_GE(block, bytes);
    EXPECT_LE(block, bytes + bytes / 4 + kPage) << bytes;
    EXPECT_GE(block, last) << bytes;  // monotonic: a larger request never gets a smaller class
    last = block;
  }
  EXPECT_EQ(BlockBytes(kPage), kPage);
  EXPECT_EQ(BlockBytes(kPage + 1), 2 * kPage);
  EXPECT_EQ(BlockBytes(9 * kPage), 10 * kPage);  // 9 pages: the class of 10 (4, 5, 6, 7 x 2^k)
}

// A freed huge block serves the next request of its size class, once; the cache never holds
// more than its bound. (Under AddressSanitizer it holds nothing, so that a use after free is
// still caught.)
TEST(HugePageAllocatorTest, AFreedBlockServesTheNextRequestOfItsSize) {
  using huge_page_internal::CachedBytes;
  HugePageAllocator<float> allocator;
  // 37 MiB: the 40 MiB class, which nothing else in this test binary uses.
  const std::size_t n = (std::size_t{37} << 20) / sizeof(float);
  float* a = allocator.allocate(n);
  a[0] = 1.0f;
  a[n - 1] = 2.0f;
  const std::size_t without_a = CachedBytes();
  allocator.deallocate(a, n);
#if defined(__SANITIZE_ADDRESS__)
  EXPECT_EQ(CachedBytes(), without_a);
  EXPECT_EQ(CachedBytes(), 0u);
  GTEST_SKIP() << "AddressSanitizer: freed blocks are not kept";
#else
  constexpr std::size_t kBlock = std::size_t{40} << 20;
  EXPECT_EQ(CachedBytes(), without_a + kBlock);
  float* b = allocator.allocate(n - 1000);  // the same class
  EXPECT_EQ(b, a);
  EXPECT_EQ(CachedBytes(), without_a);
  float* c = allocator.allocate(n);  // the block is taken: a new one
  EXPECT_NE(c, b);
  allocator.deallocate(b, n - 1000);
  allocator.deallocate(c, n);
  // A request of a smaller class (32 MiB, at least half the block) may take a cached 40 MiB
  // block; freeing it gives all 40 MiB back, which the next 40 MiB request finds.
  const std::size_t cached = CachedBytes();
  const std::size_t smaller = (std::size_t{31} << 20) / sizeof(float);
  float* d = allocator.allocate(smaller);
  EXPECT_TRUE(d == b || d == c);
  EXPECT_EQ(CachedBytes(), cached - kBlock);
  allocator.deallocate(d, smaller);
  EXPECT_EQ(CachedBytes(), cached);
  float* e = allocator.allocate(n);
  float* f = allocator.allocate(n);
  EXPECT_TRUE((e == b && f == c) || (e == c && f == b));
  allocator.deallocate(e, n);
  allocator.deallocate(f, n);
  // Freeing past the bound keeps the cache within it (the memory is never touched: virtual only).
  const std::size_t big = (std::size_t{200} << 20) / sizeof(float);  // 224 MiB blocks
  std::vector<float*> blocks;
  for (int i = 0; i < 4; ++i) blocks.push_back(allocator.allocate(big));
  for (float* p : blocks) allocator.deallocate(p, big);
  EXPECT_LE(CachedBytes(), huge_page_internal::kMostCachedBytes);
  EXPECT_GE(CachedBytes(), std::size_t{224} << 20);  // at least one of the four was kept
#endif
}

// Threads that allocate and free at once (the builder, the console) never get the same block.
TEST(HugePageAllocatorTest, ThreadsNeverShareABlock) {
  HugePageAllocator<std::uint64_t> allocator;
  const std::size_t n = (std::size_t{3} << 20) / sizeof(std::uint64_t);
  std::vector<std::thread> threads;
  std::atomic<int> clashes{0};
  for (int t = 0; t < 4; ++t) {
    threads.emplace_back([&, t] {
      for (int i = 0; i < 200; ++i) {
        std::uint64_t* p = allocator.allocate(n);
        const std::uint64_t mark = (static_cast<std::uint64_t>(t) << 32) | static_cast<unsigned>(i);
        p[0] = mark;
        p[n - 1] = mark;
        std::this_thread::yield();
        if (p[0] != mark || p[n - 1] != mark) clashes.fetch_add(1);
        allocator.deallocate(p, n);
      }
    });
  }
  for (std::thread& thread : threads) thread.join();
  EXPECT_EQ(clashes.load(), 0);
}

}  // namespace
}  // namespace keepout
