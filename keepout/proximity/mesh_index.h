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
/// the centroids' longest axis, up to 4 triangles a leaf) over the triangles, queried in double
/// precision (the nodes' boxes are kept in float, exact for float vertices). A triangle whose
/// plane is no nearer than the best so far is not tested.
/// Immutable after construction.
class MeshIndex {
 public:
  /// @throws InputError if a triangle uses a vertex that does not exist, or a vertex is not
  ///         finite.
  explicit MeshIndex(const TriangleMesh& mesh);

  /// A query this close to a triangle is on the mesh: the search stops there. 1 nm is below the
  /// float vertices' own precision (6e-9 m at 0.1 m), so the answer is exact to that precision.
  static constexpr double kOnMesh_m = 1e-9;
  /// A plane's distance is computed in double from float vertices: this much is allowed for its
  /// rounding when it rules a triangle out (far below kOnMesh_m).
  static constexpr double kPlaneRounding_m = 1e-12;

  /// The closest point on the triangles. Allocates nothing and throws nothing: the traversal
  /// keeps a fixed-size stack. An empty mesh or a non-finite query gives found() == false;
  /// ClosestPoint::index is the triangle.
  ///
  /// `hint`, a triangle (ClosestPoint::index) likely to be near, such as the answer for the
  /// previous position of a point that moves, starts the search with that triangle's distance as
  /// the bound: the answer is the same, found sooner. An out-of-range hint is ignored.
  ///
  /// With `relative_slack` s > 0 the answer is a point of the mesh no farther than (1 + s) times
  /// the least distance (the search leaves out every node that cannot be nearer than that): a
  /// far query (a proximity display, 1-5 cm away) then no longer tests the many triangles that
  /// are almost as near as the nearest.
  ClosestPoint Nearest(const Eigen::Vector3d& query, std::uint32_t hint = ClosestPoint::kNone,
                       double relative_slack = 0) const noexcept;

  /// True if some triangle is within `radius` of the query (false for an empty mesh, or a
  /// non-finite query or radius). Cheaper than Nearest when nothing is near: only the boxes
  /// within the radius are searched, and the first triangle found ends it. `hint` is tried first.
  bool AnyWithin(const Eigen::Vector3d& query, double radius,
                 std::uint32_t hint = ClosestPoint::kNone) const noexcept;

  std::size_t triangle_count() const { return triangles_.size(); }

 private:
  struct Node {
    float lo[3], hi[3];       // the box (the vertices are floats: exact): 32 bytes a node
    std::uint32_t first = 0;  // leaf: first triangle in order_; inner: right child
    std::uint32_t count = 0;  // leaf: number of triangles; inner: 0 (left child is this + 1)
    double SquaredDistance(const Eigen::Vector3d& q) const noexcept;
  };
  struct BuildItem {
    float centroid[3];
    std::uint32_t triangle;
  };
  std::uint32_t Build(std::vector<BuildItem>& items, const std::vector<std::array<float, 6>>& boxes,
                      std::uint32_t begin, std::uint32_t end, int depth);

  std::vector<std::array<Eigen::Vector3d, 3>> triangles_;  // leaf by leaf once built
  // Each triangle's plane (unit normal n, offset o: n.x = o; zero for a degenerate triangle),
  // in the same order: |n.q - o| is a lower bound on the distance, and rules most triangles of a
  // leaf out with one dot product instead of a closest-point test.
  std::vector<Eigen::Vector4d> planes_;
  std::vector<std::uint32_t> order_;        // the input index of each, grouped by leaf
  std::vector<std::uint32_t> position_;     // where each input triangle is in triangles_
  std::vector<Node> nodes_;
  static constexpr int kMaxDepth = 60;  // the stack below holds a path plus siblings


};

}  // namespace keepout
