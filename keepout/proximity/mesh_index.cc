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
  }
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
  nodes_[index].box = box;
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

ClosestPoint MeshIndex::Nearest(const Eigen::Vector3d& query) const noexcept {
  ClosestPoint best;
  if (nodes_.empty() || !query.allFinite()) return best;
  double best2 = std::numeric_limits<double>::infinity();
  // Depth-first, nearer child first; each level pushes at most one sibling, so a path of at most
  // kMaxDepth + 1 nodes needs no more than this.
  std::array<std::uint32_t, kMaxDepth + 2> stack;
  int top = 0;
  stack[top++] = 0;
  while (top > 0) {
    const Node& node = nodes_[stack[--top]];
    if (node.box.squaredExteriorDistance(query) >= best2) continue;
    if (node.count > 0) {
      for (std::uint32_t i = node.first; i < node.first + node.count; ++i) {
        const auto& t = triangles_[i];
        const Eigen::Vector3d c = ClosestPointOnTriangle(query, t[0], t[1], t[2]);
        const double d2 = (c - query).squaredNorm();
        if (d2 < best2) {
          best2 = d2;
          best.point = c;
          best.index = order_[i];
        }
      }
      continue;
    }
    const std::uint32_t left = static_cast<std::uint32_t>(&node - nodes_.data()) + 1,
                        right = node.first;
    const double dl = nodes_[left].box.squaredExteriorDistance(query);
    const double dr = nodes_[right].box.squaredExteriorDistance(query);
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
