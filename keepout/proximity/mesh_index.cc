#include "keepout/proximity/mesh_index.h"

#include <algorithm>
#include <cmath>
#include <limits>

#include "keepout/common/error.h"

namespace keepout {

MeshIndex::MeshIndex(const TriangleMesh& mesh) {
  mesh.Validate();
  const std::size_t n = mesh.triangles.size();
  // The build works on float copies packed together (the vertices are floats, so each
  // triangle's float box is exact): a centroid and an index to partition, a box to merge.
  std::vector<BuildItem> items(n);
  std::vector<std::array<float, 6>> boxes(n);
  for (std::size_t t = 0; t < n; ++t) {
    const Eigen::Vector3f* v[3];
    for (int k = 0; k < 3; ++k) {
      v[k] = &mesh.vertices[mesh.triangles[t][k]];
      if (!v[k]->allFinite()) {
        throw InputError("triangle " + std::to_string(t) + " has a non-finite vertex");
      }
    }
    const Eigen::Vector3f lo = v[0]->cwiseMin(*v[1]).cwiseMin(*v[2]);
    const Eigen::Vector3f hi = v[0]->cwiseMax(*v[1]).cwiseMax(*v[2]);
    boxes[t] = {lo.x(), lo.y(), lo.z(), hi.x(), hi.y(), hi.z()};
    const Eigen::Vector3f c = (*v[0] + *v[1] + *v[2]) / 3.0f;
    items[t] = {{c.x(), c.y(), c.z()}, static_cast<std::uint32_t>(t)};
  }
  if (n > 0) {
    nodes_.reserve(2 * n);
    Build(items, boxes, 0, static_cast<std::uint32_t>(n), 0);
  }
  // The triangles in double, leaf by leaf, so a leaf's are contiguous in memory.
  order_.resize(n);
  position_.resize(n);
  triangles_.resize(n);
  planes_.resize(n);
  for (std::size_t i = 0; i < n; ++i) {
    const std::uint32_t t = items[i].triangle;
    order_[i] = t;
    position_[t] = static_cast<std::uint32_t>(i);
    for (int k = 0; k < 3; ++k) triangles_[i][k] = mesh.vertices[mesh.triangles[t][k]].cast<double>();
    const auto& v = triangles_[i];
    const Eigen::Vector3d normal = (v[1] - v[0]).cross(v[2] - v[0]);
    const double area2 = normal.norm();
    // A sliver's normal is not to be trusted: its plane bounds nothing (the triangle is tested).
    if (area2 > 1e-18 && area2 > 1e-12 * (v[1] - v[0]).squaredNorm()) {
      const Eigen::Vector3d unit = normal / area2;
      planes_[i] << unit, unit.dot(v[0]);
    } else {
      planes_[i].setZero();
    }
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

std::uint32_t MeshIndex::Build(std::vector<BuildItem>& items,
                               const std::vector<std::array<float, 6>>& boxes, std::uint32_t begin,
                               std::uint32_t end, int depth) {
  const auto index = static_cast<std::uint32_t>(nodes_.size());
  nodes_.emplace_back();
  if (end - begin <= 4 || depth >= kMaxDepth) {
    Node& leaf = nodes_[index];
    for (int k = 0; k < 3; ++k) {
      leaf.lo[k] = INFINITY;
      leaf.hi[k] = -INFINITY;
    }
    for (std::uint32_t i = begin; i < end; ++i) {
      const std::array<float, 6>& b = boxes[items[i].triangle];
      for (int k = 0; k < 3; ++k) {
        leaf.lo[k] = std::min(leaf.lo[k], b[k]);
        leaf.hi[k] = std::max(leaf.hi[k], b[k + 3]);
      }
    }
    leaf.first = begin;
    leaf.count = end - begin;
    return index;
  }
  // Split at the median centroid along the axis where the centroids spread most.
  float lo[3] = {INFINITY, INFINITY, INFINITY}, hi[3] = {-INFINITY, -INFINITY, -INFINITY};
  for (std::uint32_t i = begin; i < end; ++i) {
    for (int k = 0; k < 3; ++k) {
      lo[k] = std::min(lo[k], items[i].centroid[k]);
      hi[k] = std::max(hi[k], items[i].centroid[k]);
    }
  }
  int axis = 0;
  for (int k = 1; k < 3; ++k) {
    if (hi[k] - lo[k] > hi[axis] - lo[axis]) axis = k;
  }
  const std::uint32_t middle = begin + (end - begin) / 2;
  std::nth_element(items.begin() + begin, items.begin() + middle, items.begin() + end,
                   [axis](const BuildItem& a, const BuildItem& b) {
                     return a.centroid[axis] < b.centroid[axis];
                   });
  Build(items, boxes, begin, middle, depth + 1);  // the left child is index + 1
  const std::uint32_t right = Build(items, boxes, middle, end, depth + 1);
  // The box is the children's (nodes_ may have grown: index afresh).
  Node& node = nodes_[index];
  const Node &l = nodes_[index + 1], &r = nodes_[right];
  for (int k = 0; k < 3; ++k) {
    node.lo[k] = std::min(l.lo[k], r.lo[k]);
    node.hi[k] = std::max(l.hi[k], r.hi[k]);
  }
  node.first = right;
  node.count = 0;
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
    const Eigen::Vector4d& plane = planes_[i];
    const double h = std::fabs(plane.head<3>().dot(query) - plane[3]) - kPlaneRounding_m;
    if (h > 0 && h * h * widen >= best2) return;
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
  // Each entry keeps its node's (widened) box distance, computed when it was pushed.
  struct Entry {
    std::uint32_t node;
    double d2;
  };
  std::array<Entry, kMaxDepth + 2> stack;
  int top = 0;
  stack[top++] = {0, nodes_[0].SquaredDistance(query) * widen};
  while (top > 0 && best2 > kOnMesh2) {
    const Entry entry = stack[--top];
    if (entry.d2 >= best2) continue;
    const Node& node = nodes_[entry.node];
    if (node.count > 0) {
      for (std::uint32_t i = node.first; i < node.first + node.count; ++i) test(i);
      continue;
    }
    const std::uint32_t left = entry.node + 1, right = node.first;
    const double dl = nodes_[left].SquaredDistance(query) * widen;
    const double dr = nodes_[right].SquaredDistance(query) * widen;
    // Push the farther child first, so the nearer is visited next.
    if (dl <= dr) {
      if (dr < best2) stack[top++] = {right, dr};
      if (dl < best2) stack[top++] = {left, dl};
    } else {
      if (dl < best2) stack[top++] = {left, dl};
      if (dr < best2) stack[top++] = {right, dr};
    }
  }
  if (best.found()) best.distance = std::sqrt(best2);
  return best;
}

bool MeshIndex::AnyWithin(const Eigen::Vector3d& query, double radius,
                          std::uint32_t hint) const noexcept {
  if (nodes_.empty() || !query.allFinite() || !std::isfinite(radius) || radius < 0) return false;
  const double r2 = radius * radius;
  auto within = [&](std::uint32_t i) {
    const Eigen::Vector4d& plane = planes_[i];
    if (std::fabs(plane.head<3>().dot(query) - plane[3]) - kPlaneRounding_m > radius) return false;
    const auto& t = triangles_[i];
    return (ClosestPointOnTriangle(query, t[0], t[1], t[2]) - query).squaredNorm() <= r2;
  };
  if (hint < position_.size() && within(position_[hint])) return true;
  std::array<std::uint32_t, kMaxDepth + 2> stack;
  int top = 0;
  stack[top++] = 0;
  while (top > 0) {
    const Node& node = nodes_[stack[--top]];
    if (node.SquaredDistance(query) > r2) continue;
    if (node.count > 0) {
      for (std::uint32_t i = node.first; i < node.first + node.count; ++i) {
        if (within(i)) return true;
      }
      continue;
    }
    stack[top++] = node.first;
    stack[top++] = static_cast<std::uint32_t>(&node - nodes_.data()) + 1;
  }
  return false;
}

}  // namespace keepout
