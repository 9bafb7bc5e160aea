#pragma once

#include <array>
#include <cmath>
#include <cstdint>
#include <vector>

#include <Eigen/Core>
#include <Eigen/Geometry>

#include "keepout/cloud/triangle_mesh.h"
#include "keepout/common/huge_page_allocator.h"
#include "keepout/proximity/closest_point.h"

namespace keepout {

/// Exact closest-point queries on a triangle mesh: a bounding-volume hierarchy (median split on
/// the centroids' longest axis, up to 4 triangles a leaf) over the triangles, queried in double
/// precision (the nodes' boxes are kept in float, exact for float vertices). Each node of up to
/// 4096 triangles also keeps a slab: the range of its vertices along the mean normal of its
/// triangles. A patch of tissue
/// is thin along its normal where its box is not (a tilted or curved patch fills a fraction of
/// its box), so the larger of the two distances rules out most of the nodes a far query would
/// otherwise open. A triangle whose plane is no nearer than the best so far is not tested.
/// Immutable after construction.
class MeshIndex {
 public:
  /// An index of no triangles (every query: found() == false).
  MeshIndex() = default;

  /// `threads` (0: up to two, as the machine has them) share the build: the two halves of the
  /// root's split are built side by side, into the same layout a single thread makes, so the
  /// index and every answer are the same whatever the count.
  /// @throws InputError if a triangle uses a vertex that does not exist, or a vertex is not
  ///         finite.
  explicit MeshIndex(const TriangleMesh& mesh, int threads = 0);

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
  struct BuildItem {
    float centroid[3];
    std::uint32_t triangle;
  };
  // The points v with lo <= axis.v <= hi, |axis| <= 1 (a zero axis: all of space). Gap(q) is
  // then a lower bound on the distance from q to any point in it (<= 0: q is in it).
  struct Slab {
    float axis[3] = {0, 0, 0};
    float lo = 0, hi = 0;
    double Gap(const Eigen::Vector3d& q) const noexcept;
  };
  // The slab along `direction` (any length; zero or non-finite gives no slab) holding points.
  class SlabBuilder {
   public:
    explicit SlabBuilder(const Eigen::Vector3d& direction);
    void Add(const Eigen::Vector3f& point);
    Slab Finish() const;

   private:
    Slab slab_;
    bool valid_ = false;
    double lo_ = INFINITY, hi_ = -INFINITY;
  };
  struct Node {
    float lo[3], hi[3];       // the box (the vertices are floats: exact)
    std::uint32_t first = 0;  // leaf: first triangle in order_; inner: the left child
    std::uint32_t count = 0;  // leaf: number of triangles; inner: 0 (the right child is first + 1)
    // The node's vertices along the mean normal of its triangles.
    Slab slab;
    // A vertex of the node's middle triangle (`rep`, its place in triangles_): its distance is an
    // upper bound on the node's, and a close one for a far query (a point off to the side by s
    // at distance d is only about s^2 / 2d farther), so a search has a good bound from the top
    // levels down and opens few nodes.
    float rep_point[3] = {0, 0, 0};
    std::uint32_t rep = 0;
    // A lower bound on the squared distance from q to the node's triangles: the larger of the
    // box's and the slab's.
    double SquaredDistance(const Eigen::Vector3d& q) const noexcept;
  };
  // A triangle as the mesh has it (float vertices: read into double exactly) and its plane, as
  // a slab along its normal (rounded outwards, so float holds it): the plane's distance rules
  // most triangles of a leaf out with one dot product instead of a closest-point test. A sliver's
  // normal is not trusted: it has no slab and is always tested. 56 bytes a triangle.
  struct Triangle {
    Eigen::Vector3f v[3];
    Slab plane;
  };
  // The build's scratch, large and short-lived: on huge pages too (a 4 KiB page fault costs
  // microseconds in a VM, and the build touches tens of megabytes).
  using Items = std::vector<BuildItem, HugePageAllocator<BuildItem>>;
  using Boxes = std::vector<std::array<float, 6>, HugePageAllocator<std::array<float, 6>>>;
  // How many nodes Build makes for `count` triangles (a leaf holds up to 4; the median split
  // halves a node's count, so the shape of the tree depends on the count alone).
  static std::uint32_t NodeCount(std::uint32_t count);
  // Splits items [begin, end) at the median of the axis where their centroids spread most;
  // scratch (as long as items) is used in the same range.
  static std::uint32_t Split(Items& items, Items& scratch, std::uint32_t begin, std::uint32_t end);
  // Fills node `index` (already in nodes_) with triangles [begin, end) of items; its
  // descendants take the nodes from *next on (depth-first, children side by side).
  void Build(Items& items, Items& scratch, const Boxes& boxes, std::uint32_t index,
             std::uint32_t begin, std::uint32_t end, int depth, std::uint32_t* next);
  // Inner node `index`'s box from its children's.
  void MergeChildBoxes(std::uint32_t index);
  // Once the triangles are in leaf order: the slab of the node and of every node below it.
  // Returns the sum of its triangles' normals (each as long as twice its area) and sets the
  // range of triangles it holds.
  Eigen::Vector3d SetSlabs(std::uint32_t index, std::uint32_t* begin, std::uint32_t* end);
  // SetSlabs' last step for node `index` holding triangles [begin, end) with summed normal sum.
  void FinishSlab(std::uint32_t index, const Eigen::Vector3d& sum, std::uint32_t begin,
                  std::uint32_t end);

  // The arrays a search reads at random, on huge pages where the kernel allows.
  std::vector<Triangle, HugePageAllocator<Triangle>> triangles_;  // leaf by leaf once built
  std::vector<std::uint32_t> order_;     // the input index of each, grouped by leaf
  std::vector<std::uint32_t> position_;  // where each input triangle is in triangles_
  std::vector<Node, HugePageAllocator<Node>> nodes_;
  static constexpr int kMaxDepth = 60;  // the stack below holds a path plus siblings
};

}  // namespace keepout
