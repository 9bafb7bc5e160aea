#include "keepout/proximity/mesh_index.h"

#include <algorithm>
#include <array>
#include <cmath>
#include <limits>
#include <type_traits>

#include "keepout/common/contract.h"
#include "keepout/common/error.h"
#include "keepout/common/parallel.h"

namespace keepout {

namespace {

// Below this many triangles a second thread costs more than it saves.
constexpr std::size_t kParallelTriangles = 8192;

// A node of more triangles keeps no slab. Computing a node's slab reads all of its vertices, so
// each level of the tree costs a pass over the mesh, and the top levels' passes run from memory,
// not cache: without them the build is about 9 % faster (246 k triangles, one thread). They
// bound little (a node that large holds both sides of a solid, or a fold), and only the top
// levels lack them: a search opens at most those few nodes more, whose children have slabs.
constexpr std::uint32_t kMostTrianglesWithASlab = 4096;

// A node's slab axis is the sum of its triangles' normals. A normal turned the other way (the far
// side of a thin part) counts along the same line.
void AddAlongTheLine(const Eigen::Vector3d& normal, Eigen::Vector3d* sum) {
  *sum += sum->dot(normal) < 0 ? Eigen::Vector3d(-normal) : normal;
}

}  // namespace

MeshIndex::MeshIndex(const TriangleMesh& mesh, int threads) {
  mesh.Validate();
  const std::size_t n = mesh.triangles.size();
  // A non-finite vertex is named by the first triangle that uses it (the passes below then run
  // on any number of threads without throwing).
  for (std::size_t t = 0; t < n; ++t) {
    for (int k = 0; k < 3; ++k) {
      if (!mesh.vertices[mesh.triangles[t][k]].allFinite()) {
        throw InputError("triangle " + std::to_string(t) + " has a non-finite vertex");
      }
    }
  }
  const int workers = n >= kParallelTriangles ? ResolveThreads(threads, 2) : 1;
  // The build works on float copies packed together (the vertices are floats, so each
  // triangle's float box is exact): a centroid and an index to partition, a box to merge.
  Items items(n);
  Boxes boxes(n);
  ForEachPart(workers, n, [&](int, std::size_t first, std::size_t last) {
    for (std::size_t t = first; t < last; ++t) {
      const Eigen::Vector3f& a = mesh.vertices[mesh.triangles[t][0]];
      const Eigen::Vector3f& b = mesh.vertices[mesh.triangles[t][1]];
      const Eigen::Vector3f& c = mesh.vertices[mesh.triangles[t][2]];
      const Eigen::Vector3f lo = a.cwiseMin(b).cwiseMin(c), hi = a.cwiseMax(b).cwiseMax(c);
      boxes[t] = {lo.x(), lo.y(), lo.z(), hi.x(), hi.y(), hi.z()};
      const Eigen::Vector3f centroid = (a + b + c) / 3.0f;
      items[t] = {{centroid.x(), centroid.y(), centroid.z()}, static_cast<std::uint32_t>(t)};
    }
  });
  if (n > 0) {
    const auto count = static_cast<std::uint32_t>(n);
    nodes_.resize(NodeCount(count));
    Items scratch(n);
    std::uint32_t next = 1;
    if (workers >= 2 && count > 4) {
      // The root's split here, its halves side by side. The layout is a single thread's: the
      // children at 1 and 2, the left one's descendants from 3, the right one's after them.
      const std::uint32_t middle = Split(items, scratch, 0, count);
      std::uint32_t next_left = 3, next_right = 3 + NodeCount(middle) - 1;
      ForEachPart(2, 2, [&](int part, std::size_t, std::size_t) {
        if (part == 0) {
          Build(items, scratch, boxes, 1, 0, middle, 1, &next_left);
        } else {
          Build(items, scratch, boxes, 2, middle, count, 1, &next_right);
        }
      });
      nodes_[0].first = 1;
      nodes_[0].count = 0;
      MergeChildBoxes(0);
      KEEPOUT_DASSERT(next_left == 3 + NodeCount(middle) - 1);
      next = next_right;
    } else {
      Build(items, scratch, boxes, 0, 0, count, 0, &next);
    }
    KEEPOUT_DASSERT(next == nodes_.size());
  }
  // The triangles, leaf by leaf, so a leaf's are contiguous in memory.
  order_.resize(n);
  position_.resize(n);
  triangles_.resize(n);
  ForEachPart(workers, n, [&](int, std::size_t first, std::size_t last) {
    for (std::size_t i = first; i < last; ++i) {
      const std::uint32_t t = items[i].triangle;
      order_[i] = t;
      position_[t] = static_cast<std::uint32_t>(i);
      Triangle& triangle = triangles_[i];
      for (int k = 0; k < 3; ++k) triangle.v[k] = mesh.vertices[mesh.triangles[t][k]];
      const Eigen::Vector3d a = triangle.v[0].cast<double>(), b = triangle.v[1].cast<double>(),
                            c = triangle.v[2].cast<double>();
      const Eigen::Vector3d normal = (b - a).cross(c - a);
      const double area2 = normal.norm();
      // A sliver's normal is not to be trusted: its plane bounds nothing (the triangle is
      // tested).
      if (area2 > 1e-18 && area2 > 1e-12 * (b - a).squaredNorm()) {
        SlabBuilder plane(normal);
        for (const Eigen::Vector3f& v : triangle.v) plane.Add(v);
        triangle.plane = plane.Finish();
      }
    }
  });
  if (n > 0) {
    if (workers >= 2 && nodes_[0].count == 0) {
      // The two subtrees' slabs side by side, then the root's from theirs.
      Eigen::Vector3d sums[2];
      std::uint32_t ranges[2][2];
      ForEachPart(2, 2, [&](int part, std::size_t, std::size_t) {
        sums[part] =
            SetSlabs(static_cast<std::uint32_t>(1 + part), &ranges[part][0], &ranges[part][1]);
      });
      Eigen::Vector3d sum = Eigen::Vector3d::Zero();
      for (const Eigen::Vector3d& normal : sums) AddAlongTheLine(normal, &sum);
      FinishSlab(0, sum, ranges[0][0], ranges[1][1]);
    } else {
      std::uint32_t begin = 0, end = 0;
      SetSlabs(0, &begin, &end);
    }
  }
}

std::uint32_t MeshIndex::NodeCount(std::uint32_t count) {
  // A count below 2^32 halves to 4 or fewer within 31 levels: kMaxDepth is never what stops it.
  if (count <= 4) return 1;
  return 1 + NodeCount(count / 2) + NodeCount(count - count / 2);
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
    const double below = static_cast<double>(lo[k]) - q[k],
                 above = q[k] - static_cast<double>(hi[k]);
    const double out = std::max({below, above, 0.0});
    d2 += out * out;
  }
  const double h = slab.Gap(q);
  return h > 0 ? std::max(d2, h * h) : d2;
}

Eigen::Vector3d MeshIndex::SetSlabs(std::uint32_t index, std::uint32_t* begin, std::uint32_t* end) {
  // The node's triangles are triangles_[begin, end) (a leaf's own; an inner node's are its
  // children's, side by side). Its axis is their area-weighted mean normal (any axis gives a true
  // bound; this one a thin slab for a patch of a surface, a thick one for a fold or a corner),
  // summed from the children's.
  Node& node = nodes_[index];
  Eigen::Vector3d sum = Eigen::Vector3d::Zero();
  auto add = [&sum](const Eigen::Vector3d& normal) { AddAlongTheLine(normal, &sum); };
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
  FinishSlab(index, sum, *begin, *end);
  return sum;
}

void MeshIndex::FinishSlab(std::uint32_t index, const Eigen::Vector3d& sum, std::uint32_t begin,
                           std::uint32_t end) {
  Node& done = nodes_[index];
  done.slab = Slab{};  // all of space
  if (end - begin <= kMostTrianglesWithASlab) {
    SlabBuilder slab(sum);
    for (std::uint32_t i = begin; i < end; ++i) {
      for (const Eigen::Vector3f& v : triangles_[i].v) slab.Add(v);
    }
    done.slab = slab.Finish();
  }
  done.rep = begin + (end - begin) / 2;
  for (int k = 0; k < 3; ++k) done.rep_point[k] = triangles_[done.rep].v[0][k];
}

std::uint32_t MeshIndex::Split(Items& items, Items& scratch, std::uint32_t begin,
                               std::uint32_t end) {
  // The median centroid along the axis where the centroids spread most.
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
  auto select = [&](std::uint32_t first, std::uint32_t last) {
    auto by = [&](auto along) {
      std::nth_element(items.begin() + first, items.begin() + middle, items.begin() + last,
                       [](const BuildItem& a, const BuildItem& b) {
                         return a.centroid[decltype(along)::value] <
                                b.centroid[decltype(along)::value];
                       });
    };
    if (axis == 0) by(std::integral_constant<int, 0>{});
    if (axis == 1) by(std::integral_constant<int, 1>{});
    if (axis == 2) by(std::integral_constant<int, 2>{});
  };
  const float span = hi[axis] - lo[axis];
  // About 2 items a bin, at most 2048 bins (the histogram stays in L1), down to 8 items: two
  // streaming passes beat nth_element's branches even for a few dozen (the build 12 % faster).
  const std::uint32_t bins = std::min<std::uint32_t>(2048, (end - begin) / 2);
  if (bins < 4 || !(span > 0) || !std::isfinite(span)) {
    select(begin, end);
    return middle;
  }
  // Otherwise a histogram of the centroids in `bins` bins of the span (the bin grows with
  // the centroid, so every item of a lower bin is no greater than any of a higher one) finds the
  // median's bin; the items are moved below, into and above it in one stable pass, and only the
  // median's bin is left to select in. Two streaming passes instead of quickselect's branches.
  const float scale = static_cast<float>(bins) / span;
  const float origin = lo[axis];
  auto bin = [&](const BuildItem& item) {
    const float x = (item.centroid[axis] - origin) * scale;
    return std::min(bins - 1, static_cast<std::uint32_t>(std::max(0.0f, x)));
  };
  std::array<std::uint32_t, 2048> counts;
  std::fill_n(counts.begin(), bins, 0u);
  for (std::uint32_t i = begin; i < end; ++i) ++counts[bin(items[i])];
  std::uint32_t below = 0, median_bin = 0;
  while (below + counts[median_bin] <= middle - begin) below += counts[median_bin++];
  std::uint32_t next_low = begin, next_mid = begin + below,
                next_high = begin + below + counts[median_bin];
  const std::uint32_t mid_end = next_high;
  for (std::uint32_t i = begin; i < end; ++i) {
    const std::uint32_t b = bin(items[i]);
    std::uint32_t& to = b < median_bin ? next_low : b == median_bin ? next_mid : next_high;
    scratch[to++] = items[i];
  }
  std::copy(scratch.begin() + begin, scratch.begin() + end, items.begin() + begin);
  select(begin + below, mid_end);
  return middle;
}

void MeshIndex::MergeChildBoxes(std::uint32_t index) {
  Node& node = nodes_[index];
  const Node &l = nodes_[node.first], &r = nodes_[node.first + 1];
  for (int k = 0; k < 3; ++k) {
    node.lo[k] = std::min(l.lo[k], r.lo[k]);
    node.hi[k] = std::max(l.hi[k], r.hi[k]);
  }
}

void MeshIndex::Build(Items& items, Items& scratch, const Boxes& boxes, std::uint32_t index,
                      std::uint32_t begin, std::uint32_t end, int depth, std::uint32_t* next) {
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
  const std::uint32_t middle = Split(items, scratch, begin, end);
  // The children side by side: a visit reads both boxes from one place.
  const std::uint32_t left = *next;
  *next += 2;
  Build(items, scratch, boxes, left, begin, middle, depth + 1, next);
  Build(items, scratch, boxes, left + 1, middle, end, depth + 1, next);
  nodes_[index].first = left;
  nodes_[index].count = 0;
  MergeChildBoxes(index);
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
    const double d2 =
        (Eigen::Vector3d(node.rep_point[0], node.rep_point[1], node.rep_point[2]) - query)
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
