#include "keepout/common/bucket_sort.h"

#include <algorithm>
#include <random>
#include <vector>

#include <gtest/gtest.h>

namespace keepout {
namespace {

struct Record {
  std::uint32_t bucket, value, input;  // input: the record's place before sorting
  bool operator==(const Record&) const = default;
};

// Against std::stable_sort by (bucket, value): the same order, ties in input order, for buckets
// empty, of one record and of many, and for no records at all.
TEST(BucketSortTest, OrdersAsAStableSortByBucketThenLess) {
  std::mt19937 rng(4);
  for (const std::size_t buckets : {1u, 7u, 1000u}) {
    for (const std::size_t count : {0u, 1u, 50u, 5000u}) {
      std::uniform_int_distribution<std::uint32_t> bucket(0,
                                                          static_cast<std::uint32_t>(buckets - 1)),
          value(0, 3);
      std::vector<Record> records;
      for (std::uint32_t i = 0; i < count; ++i) records.push_back({bucket(rng), value(rng), i});
      auto less = [](const Record& a, const Record& b) { return a.value < b.value; };
      const std::vector<Record> sorted = BucketSort(
          records, buckets, [](const Record& r) { return r.bucket; }, less);
      std::vector<Record> expected = records;
      std::stable_sort(expected.begin(), expected.end(), [&](const Record& a, const Record& b) {
        return a.bucket != b.bucket ? a.bucket < b.bucket : less(a, b);
      });
      ASSERT_EQ(sorted, expected) << buckets << " buckets, " << count << " records";
    }
  }
}

}  // namespace
}  // namespace keepout
