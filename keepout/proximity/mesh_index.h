#pragma once

#include <array>
#include <cstdint>
#include <vector>

#include <Eigen/Core>
#include <Eigen/Geometry>

#include "keepout/cloud/triangle_mesh.h"
#include "keepout/proximity/closest_point.h"

namespace keepout {

/// Exact closest-point queries on a triangle mesh: a bounding-volume hierarchy (median split on
/// the longest axis, up to 4 triangles a leaf) over the triangles, in double precision.
/// Immutable after construction.
class MeshIndex {
 public:
  /// @throws InputError if a triangle uses a vertex that does not exist, or a vertex is not
  ///         finite.
  explicit MeshIndex(const TriangleMesh& mesh);

  /// The closest point on the triangles. Allocates nothing and throws nothing: the traversal
  /// keeps a fixed-size stack. An empty mesh or a non-finite query gives found() == false;
  /// ClosestPoint::index is the triangle.
  ClosestPoint Nearest(const Eigen::Vector3d& query) const noexcept;

  std::size_t triangle_count() const { return triangles_.size(); }

 private:
  struct Node {
    Eigen::AlignedBox3d box;
    std::uint32_t first = 0;  // leaf: first triangle in order_; inner: right child
    std::uint32_t count = 0;  // leaf: number of triangles; inner: 0 (left child is this + 1)
  };
  std::uint32_t Build(std::uint32_t begin, std::uint32_t end, int depth);

  std::vector<std::array<Eigen::Vector3d, 3>> triangles_;  // leaf by leaf once built
  std::vector<std::uint32_t> order_;        // the input index of each, grouped by leaf
  std::vector<Eigen::Vector3d> centroids_;  // input order; only while building
  std::vector<Node> nodes_;
  static constexpr int kMaxDepth = 60;  // the stack below holds a path plus siblings
};

}  // namespace keepout
