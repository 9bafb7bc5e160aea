#include "keepout/common/huge_page_allocator.h"

#include <cstdint>
#include <numeric>
#include <vector>

#include <gtest/gtest.h>

namespace keepout {
namespace {

TEST(HugePageAllocatorTest, LargeBlocksAreAlignedToAHugePageAndHoldTheirValues) {
  // 3 MiB of doubles: one block past the threshold (whether the kernel backs it with huge pages
  // is its choice; the bench measures that, a test cannot rely on it).
  std::vector<double, HugePageAllocator<double>> big(3 << 17);
  EXPECT_EQ(reinterpret_cast<std::uintptr_t>(big.data()) % HugePageAllocator<double>::kHugePage, 0u);
  std::iota(big.begin(), big.end(), 0.0);
  big.push_back(-1);  // grows: a new block, the values copied over
  EXPECT_EQ(reinterpret_cast<std::uintptr_t>(big.data()) % HugePageAllocator<double>::kHugePage, 0u);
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
}

}  // namespace
}  // namespace keepout
