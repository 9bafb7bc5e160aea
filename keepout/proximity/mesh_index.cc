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
    nodes_.emplace_back();
    Build(items, boxes, 0, 0, static_cast<std::uint32_t>(n), 0);
  }
  // The triangles, leaf by leaf, so a leaf's are contiguous in memory.
  order_.resize(n);
  position_.resize(n);
  triangles_.resize(n);
  for (std::size_t i = 0; i < n; ++i) {
    const std::uint32_t t = items[i].triangle;
    order_[i] = t;
    position_[t] = static_cast<std::uint32_t>(i);
    Triangle& triangle = triangles_[i];
    for (int k = 0; k < 3; ++k) triangle.v[k] = mesh.vertices[mesh.triangles[t][k]];
    const Eigen::Vector3d a = triangle.v[0].cast<double>(), b = triangle.v[1].cast<double>(),
                          c = triangle.v[2].cast<double>();
    const Eigen::Vector3d normal = (b - a).cross(c - a);
    const double area2 = normal.norm();
    // A sliver's normal is not to be trusted: its plane bounds nothing (the triangle is tested).
    if (area2 > 1e-18 && area2 > 1e-12 * (b - a).squaredNorm()) {
      SlabBuilder plane(normal);
      for (const Eigen::Vector3f& v : triangle.v) plane.Add(v);
      triangle.plane = plane.Finish();
    }
  }
  if (n > 0) {
    std::uint32_t begin = 0, end = 0;
    SetSlabs(0, &begin, &end);
  }
}

double MeshIndex::Slab::Gap(const Eigen::Vector3d& q) const noexcept {
  const double along = static_cast<double>(axis[0]) * q[0] + static_cast<double>(axis[1]) * q[1] +
                       static_cast<double>(axis[2]) * q[2];
  return std::max(along - static_cast<double>(hi), static_cast<double>(lo) - along) -
         kPlaneRounding_m;
}

MeshIndex::SlabBuilder::SlabBuilder(const Eigen::Vector3d& direction) {
  const double norm = direction.norm();
  if (!(norm > 0) || !std::isfinite(norm)) return;
  // Shortened by a millionth so the float axis is no longer than 1 (its rounding is 6e-8): the
  // gap along it is then no more than the true distance.
  const Eigen::Vector3d unit = direction * ((1 - 1e-6) / norm);
  for (int k = 0; k < 3; ++k) slab_.axis[k] = static_cast<float>(unit[k]);
  valid_ = true;
}

void MeshIndex::SlabBuilder::Add(const Eigen::Vector3f& p) {
  if (!valid_) return;
  // float x float is exact in double; the sum's rounding (1e-17 m) is far below a float step.
  const double along = static_cast<double>(slab_.axis[0]) * p.x() +
                       static_cast<double>(slab_.axis[1]) * p.y() +
                       static_cast<double>(slab_.axis[2]) * p.z();
  lo_ = std::min(lo_, along);
  hi_ = std::max(hi_, along);
}

MeshIndex::Slab MeshIndex::SlabBuilder::Finish() const {
  if (!valid_ || !(lo_ <= hi_)) return Slab{};
  Slab slab = slab_;
  // Rounded to float, then one float step outwards (more than the sum's rounding).
  slab.lo = std::nextafter(static_cast<float>(lo_), -INFINITY);
  slab.hi = std::nextafter(static_cast<float>(hi_), INFINITY);
  return slab;
}

double MeshIndex::Node::SquaredDistance(const Eigen::Vector3d& q) const noexcept {
  double d2 = 0;
  for (int k = 0; k < 3; ++k) {
    const double below = static_cast<double>(lo[k]) - q[k], above = q[k] - static_cast<double>(hi[k]);
    const double out = std::max({below, above, 0.0});
    d2 += out * out;
  }
  const double h = slab.Gap(q);
  return h > 0 ? std::max(d2, h * h) : d2;
}

Eigen::Vector3d MeshIndex::SetSlabs(std::uint32_t index, std::uint32_t* begin,
                                   std::uint32_t* end) {
  // The node's triangles are triangles_[begin, end) (a leaf's own; an inner node's are its
  // children's, side by side). Its axis is their area-weighted mean normal (any axis gives a true
  // bound; this one a thin slab for a patch of a surface, a thick one for a fold or a corner),
  // summed from the children's.
  Node& node = nodes_[index];
  Eigen::Vector3d sum = Eigen::Vector3d::Zero();
  // A normal turned the other way (the far side of a thin part) counts along the same line.
  auto add = [&sum](const Eigen::Vector3d& normal) {
    sum += sum.dot(normal) < 0 ? Eigen::Vector3d(-normal) : normal;
  };
  if (node.count > 0) {
    *begin = node.first;
    *end = node.first + node.count;
    for (std::uint32_t i = *begin; i < *end; ++i) {
      const Triangle& t = triangles_[i];
      const Eigen::Vector3d a = t.v[0].cast<double>();
      add((t.v[1].cast<double>() - a).cross(t.v[2].cast<double>() - a));
    }
  } else {
    std::uint32_t middle = 0, right_begin = 0;
    const std::uint32_t left = node.first;
    add(SetSlabs(left, begin, &middle));
    add(SetSlabs(left + 1, &right_begin, end));
  }
  SlabBuilder slab(sum);
  for (std::uint32_t i = *begin; i < *end; ++i) {
    for (const Eigen::Vector3f& v : triangles_[i].v) slab.Add(v);
  }
  Node& done = nodes_[index];
  done.slab = slab.Finish();
  done.rep = *begin + (*end - *begin) / 2;
  for (int k = 0; k < 3; ++k) done.rep_point[k] = triangles_[done.rep].v[0][k];
  return sum;
}

void MeshIndex::Build(std::vector<BuildItem>& items,
                      const std::vector<std::array<float, 6>>& boxes, std::uint32_t index,
                      std::uint32_t begin, std::uint32_t end, int depth) {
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
    return;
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
  // The children side by side: a visit reads both boxes from one place.
  const auto left = static_cast<std::uint32_t>(nodes_.size());
  nodes_.emplace_back();
  nodes_.emplace_back();
  Build(items, boxes, left, begin, middle, depth + 1);
  Build(items, boxes, left + 1, middle, end, depth + 1);
  // The box is the children's (nodes_ has grown: index afresh).
  Node& node = nodes_[index];
  const Node &l = nodes_[left], &r = nodes_[left + 1];
  for (int k = 0; k < 3; ++k) {
    node.lo[k] = std::min(l.lo[k], r.lo[k]);
    node.hi[k] = std::max(l.hi[k], r.hi[k]);
  }
  node.first = left;
  node.count = 0;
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
    const Triangle& t = triangles_[i];
    const double h = t.plane.Gap(query);
    if (h > 0 && h * h * widen >= best2) return;
    const Eigen::Vector3d c = ClosestPointOnTriangle(query, t.v[0].cast<double>(),
                                                     t.v[1].cast<double>(), t.v[2].cast<double>());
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
  // Each entry keeps its node's (widened) lower bound, computed when it was pushed.
  struct Entry {
    std::uint32_t node;
    double d2;
  };
  // A node's representative vertex: a point of the mesh, so its distance is a bound to beat.
  auto represent = [&](const Node& node) {
    const double d2 = (Eigen::Vector3d(node.rep_point[0], node.rep_point[1], node.rep_point[2]) -
                       query)
                          .squaredNorm();
    if (d2 < best2) {
      best2 = d2;
      best.point << node.rep_point[0], node.rep_point[1], node.rep_point[2];
      best.index = order_[node.rep];
    }
  };
  std::array<Entry, kMaxDepth + 2> stack;
  int top = 0;
  represent(nodes_[0]);
  stack[top++] = {0, nodes_[0].SquaredDistance(query) * widen};
  while (top > 0 && best2 > kOnMesh2) {
    const Entry entry = stack[--top];
    if (entry.d2 >= best2) continue;
    const Node& node = nodes_[entry.node];
    if (node.count > 0) {
      for (std::uint32_t i = node.first; i < node.first + node.count; ++i) test(i);
      continue;
    }
    const std::uint32_t left = node.first, right = node.first + 1;
    represent(nodes_[left]);
    represent(nodes_[right]);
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
    const Triangle& t = triangles_[i];
    if (t.plane.Gap(query) > radius) return false;
    return (ClosestPointOnTriangle(query, t.v[0].cast<double>(), t.v[1].cast<double>(),
                                   t.v[2].cast<double>()) -
            query)
               .squaredNorm() <= r2;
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
    stack[top++] = node.first + 1;
    stack[top++] = node.first;
  }
  return false;
}

}  // namespace keepout
