#pragma once

// Sorting many records whose keys start with a small integer (a vertex index): a counting sort
// on that integer, then an insertion sort of each bucket's few records. O(records + buckets), where
// std::sort is O(n log n) with a branch per comparison: a mesh's half-edges grouped by their
// lower vertex, a grid's edges by their first pixel.

#include <cstddef>
#include <cstdint>
#include <vector>

namespace keepout {

/// `records` reordered by bucket_of(record) (each below `buckets`), and within a bucket by
/// less(a, b). The order of records that neither `less` nor the bucket tells apart is their
/// input order (the sort is stable). Meant for buckets of a few records each: the insertion sort
/// is quadratic in a bucket's size.
template <typename Record, typename Allocator, typename BucketOf, typename Less>
std::vector<Record, Allocator> BucketSort(const std::vector<Record, Allocator>& records,
                                          std::size_t buckets, const BucketOf& bucket_of,
                                          const Less& less) {
  std::vector<std::uint32_t> start(buckets + 1, 0);
  for (const Record& r : records) ++start[bucket_of(r) + 1];
  for (std::size_t b = 0; b < buckets; ++b) start[b + 1] += start[b];
  std::vector<Record, Allocator> sorted(records.size());
  std::vector<std::uint32_t> fill(start.begin(), start.end() - 1);
  for (const Record& r : records) sorted[fill[bucket_of(r)]++] = r;
  for (std::size_t b = 0; b < buckets; ++b) {
    for (std::uint32_t i = start[b] + 1; i < start[b + 1]; ++i) {
      const Record r = sorted[i];
      std::uint32_t j = i;
      for (; j > start[b] && less(r, sorted[j - 1]); --j) sorted[j] = sorted[j - 1];
      sorted[j] = r;
    }
  }
  return sorted;
}

}  // namespace keepout
