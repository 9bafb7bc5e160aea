#include "keepout/proximity/mesh_index.h"

#include <algorithm>
#include <cmath>
#include <limits>

#include "keepout/common/error.h"

namespace keepout {

MeshIndex::MeshIndex(const TriangleMesh& mesh) {
  mesh.Validate();
  triangles_.reserve(mesh.triangles.size());
  for (std::size_t t = 0; t < mesh.triangles.size(); ++t) {
    std::array<Eigen::Vector3d, 3> corners;
    for (int k = 0; k < 3; ++k) {
      const Eigen::Vector3f& v = mesh.vertices[mesh.triangles[t][k]];
      if (!v.allFinite()) {
        throw InputError("triangle " + std::to_string(t) + " has a non-finite vertex");
      }
      corners[k] = v.cast<double>();
    }
    triangles_.push_back(corners);
  }
  order_.resize(triangles_.size());
  for (std::uint32_t i = 0; i < order_.size(); ++i) order_[i] = i;
  if (!triangles_.empty()) {
    centroids_.reserve(triangles_.size());
    for (const auto& t : triangles_) centroids_.push_back((t[0] + t[1] + t[2]) / 3.0);
    nodes_.reserve(2 * triangles_.size());
    Build(0, static_cast<std::uint32_t>(triangles_.size()), 0);
    centroids_ = {};
    // Store the triangles leaf by leaf, so a leaf's are contiguous in memory.
    std::vector<std::array<Eigen::Vector3d, 3>> sorted;
    sorted.reserve(triangles_.size());
    for (const std::uint32_t t : order_) sorted.push_back(triangles_[t]);
    triangles_ = std::move(sorted);
    position_.resize(order_.size());
    for (std::uint32_t i = 0; i < order_.size(); ++i) position_[order_[i]] = i;
  }
}

double MeshIndex::Node::SquaredDistance(const Eigen::Vector3d& q) const noexcept {
  double d2 = 0;
  for (int k = 0; k < 3; ++k) {
    const double below = static_cast<double>(lo[k]) - q[k], above = q[k] - static_cast<double>(hi[k]);
    const double out = std::max({below, above, 0.0});
    d2 += out * out;
  }
  return d2;
}

std::uint32_t MeshIndex::Build(std::uint32_t begin, std::uint32_t end, int depth) {
  const std::uint32_t index = static_cast<std::uint32_t>(nodes_.size());
  nodes_.emplace_back();
  Eigen::AlignedBox3d box, centres;
  for (std::uint32_t i = begin; i < end; ++i) {
    const auto& t = triangles_[order_[i]];
    for (const Eigen::Vector3d& v : t) box.extend(v);
    centres.extend(centroids_[order_[i]]);
  }
  for (int k = 0; k < 3; ++k) {
    // Rounded outwards, so that the float box still holds every vertex.
    float lo = static_cast<float>(box.min()[k]), hi = static_cast<float>(box.max()[k]);
    if (static_cast<double>(lo) > box.min()[k]) lo = std::nextafter(lo, -INFINITY);
    if (static_cast<double>(hi) < box.max()[k]) hi = std::nextafter(hi, INFINITY);
    nodes_[index].lo[k] = lo;
    nodes_[index].hi[k] = hi;
  }
  if (end - begin <= 4 || depth >= kMaxDepth) {
    nodes_[index].first = begin;
    nodes_[index].count = end - begin;
    return index;
  }
  int axis;
  centres.sizes().maxCoeff(&axis);
  const std::uint32_t middle = begin + (end - begin) / 2;
  std::nth_element(
      order_.begin() + begin, order_.begin() + middle, order_.begin() + end,
      [&](std::uint32_t a, std::uint32_t b) { return centroids_[a][axis] < centroids_[b][axis]; });
  Build(begin, middle, depth + 1);  // the left child is index + 1
  const std::uint32_t right = Build(middle, end, depth + 1);
  nodes_[index].first = right;
  nodes_[index].count = 0;
  return index;
}

ClosestPoint MeshIndex::Nearest(const Eigen::Vector3d& query, std::uint32_t hint,
                                double relative_slack) const noexcept {
  ClosestPoint best;
  if (nodes_.empty() || !query.allFinite()) return best;
  double best2 = std::numeric_limits<double>::infinity();
  constexpr double kOnMesh2 = kOnMesh_m * kOnMesh_m;
  // A node is searched only if it may hold a point nearer than best / (1 + s).
  const double widen = relative_slack > 0 && std::isfinite(relative_slack)
                           ? (1 + relative_slack) * (1 + relative_slack)
                           : 1.0;
  auto test = [&](std::uint32_t i) {
    const auto& t = triangles_[i];
    const Eigen::Vector3d c = ClosestPointOnTriangle(query, t[0], t[1], t[2]);
    const double d2 = (c - query).squaredNorm();
    if (d2 < best2) {
      best2 = d2;
      best.point = c;
      best.index = order_[i];
    }
  };
  if (hint < position_.size()) {
    test(position_[hint]);
  }
  // Depth-first, nearer child first; each level pushes at most one sibling, so a path of at most
  // kMaxDepth + 1 nodes needs no more than this.
  std::array<std::uint32_t, kMaxDepth + 2> stack;
  int top = 0;
  stack[top++] = 0;
  while (top > 0 && best2 > kOnMesh2) {
    const Node& node = nodes_[stack[--top]];
    if (node.SquaredDistance(query) * widen >= best2) continue;
    if (node.count > 0) {
      for (std::uint32_t i = node.first; i < node.first + node.count; ++i) test(i);
      continue;
    }
    const std::uint32_t left = static_cast<std::uint32_t>(&node - nodes_.data()) + 1,
                        right = node.first;
    const double dl = nodes_[left].SquaredDistance(query) * widen;
    const double dr = nodes_[right].SquaredDistance(query) * widen;
    // Push the farther child first, so the nearer is visited next.
    if (dl <= dr) {
      if (dr < best2) stack[top++] = right;
      if (dl < best2) stack[top++] = left;
    } else {
      if (dl < best2) stack[top++] = left;
      if (dr < best2) stack[top++] = right;
    }
  }
  if (best.found()) best.distance = std::sqrt(best2);
  return best;
}

}  // namespace keepout
