#pragma once

#include <memory>
#include <vector>

#include <Eigen/Core>

#include "keepout/proximity/closest_point.h"

namespace keepout {

/// Exact nearest-sample queries over a point set: a tree of oriented boxes, our own.
///
/// Each node bounds its samples with a box along their principal axes, so a node on a sloped or
/// curved sheet of tissue is as thin as the sheet, not as thick as its slope. Along a tool path
/// up to 10 mm over 1.31 M samples of a wavy sheet a query tests about 80 boxes and reads 40
/// samples (p50; 127 and 100 at p99), where a k-d tree, whose axis-aligned cells are as thick as
/// the slope, read 880 samples (p50; 2,700 at p99). The tree is balanced (each node's samples
/// split at their median along its major axis), and its leaves hold at most 32 samples,
/// contiguous in memory.
///
/// The samples are kept as the floats they arrive in, and every distance is computed in double
/// from them, exactly as brute force on the input computes it. A box is a proven lower bound in
/// spite of rounding (its axes are stored in float, its extents rounded outwards and padded),
/// so the answers are brute force's. Non-finite points are left out (nothing is ever closest to
/// them); ClosestPoint::index refers to the input order. Immutable after construction.
class PointSetIndex {
 public:
  /// Builds on up to `threads` threads (0: the machine's; at most 2, for large sets only).
  /// Throws InputError for more than 2^26 (67 M) finite points.
  explicit PointSetIndex(const std::vector<Eigen::Vector3f>& points, int threads = 0);
  ~PointSetIndex();
  PointSetIndex(const PointSetIndex&) = delete;
  PointSetIndex& operator=(const PointSetIndex&) = delete;

  /// The nearest sample. Allocates nothing and throws nothing; an empty index or a non-finite
  /// query gives an answer with found() == false.
  ///
  /// `hint`, a sample (ClosestPoint::index) likely to be near, such as the answer for the
  /// previous position of a moving tool, starts the search with its distance as the bound:
  /// only samples strictly closer can replace it, so the distance is the same as without a
  /// hint, found sooner. (Among samples at exactly the same distance, the hint is kept.) An
  /// out-of-range or left-out hint is ignored.
  ClosestPoint Nearest(const Eigen::Vector3d& query,
                       std::uint32_t hint = ClosestPoint::kNone) const noexcept;

  /// The k nearest samples, nearest first, into caller-owned buffers of at least k entries:
  /// input indices and squared distances. Returns how many were found (fewer than k only for a
  /// small index; 0 for an empty index or a non-finite query). Allocates nothing.
  std::size_t KNearest(const Eigen::Vector3d& query, std::size_t k, std::uint32_t* indices,
                       double* distances2) const noexcept;

  /// Number of (finite) points indexed.
  std::size_t size() const;

  /// Number of nodes of the tree (for tests and benchmarks).
  std::size_t node_count() const;

 private:
  struct Tree;
  std::unique_ptr<Tree> tree_;
};

}  // namespace keepout
