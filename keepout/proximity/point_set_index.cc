#include "keepout/proximity/point_set_index.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <string>

#include <Eigen/Eigenvalues>
#include <Eigen/Geometry>

#include "keepout/common/contract.h"
#include "keepout/common/error.h"
#include "keepout/common/parallel.h"

namespace keepout {

namespace {

// A node of at most this many samples is a leaf (1.31 M samples make leaves of 20). Measured
// against 8, 16 and 64 (a harness outside the repository: 1.31 M samples on a wavy sheet for the
// build, a tool path and random queries; 61 k and 300 k for the 12 nearest of every sample): 16
// is 10-18 % slower than 32 at each; 64 is 4-12 % faster at all but the 12 nearest, where it is
// 5-13 % slower (the normals of a point-set volume ask those).
constexpr std::uint32_t kLeafMost = 32;

// A leaf's link: this bit, its count less one in the next five, its first sample in the rest.
constexpr std::uint32_t kLeafBit = 1u << 31;
constexpr int kCountShift = 26;
constexpr std::uint32_t kMostSamples = 1u << kCountShift;

// Below this many samples a second thread costs more than it saves.
constexpr std::size_t kParallelSamples = 1 << 15;

// A node's axes come from about this many of its samples, evenly strided (its box from all of
// them): any orthonormal axes give a valid box. Against the axes of every sample, two runs each
// in the same harness (1.31 M samples, two threads): the tool path's p99 within 3 %, random p99
// 8.0-8.9 us against 8.9-9.3, the build 363-367 ms against 381-383; strides of 16 and 64
// samples gave random p99 9.4-13.8 us.
constexpr std::size_t kAxisSamples = 256;

// The stored axes are the floats nearest an orthonormal frame, so they stretch no vector by
// more than a factor 1 + 1.1e-7 (|R_f - R| <= 2^-24 sqrt(3) in the Frobenius norm), a squared
// distance by 1 + 2.2e-7. A node is opened unless its box's squared gap exceeds the best
// squared distance times this, with room to spare.
constexpr double kStretch2 = 1 + 1e-6;

}  // namespace

struct PointSetIndex::Tree {
  struct Sample {
    float x, y, z;
    std::uint32_t original;  // input index
  };

  // An oriented box: rows of `axes` are its unit axes, `centre` its centre, `half` its half
  // extents along them, rounded outwards. 64 bytes: one cache line.
  struct alignas(64) Node {
    float axes[9];
    float centre[3];
    float half[3];
    std::uint32_t link;  // inner: the first child's index (the second is next to it); leaf: above

    Eigen::Vector3d FromCentre(const double* q) const noexcept {
      return {q[0] - static_cast<double>(centre[0]), q[1] - static_cast<double>(centre[1]),
              q[2] - static_cast<double>(centre[2])};
    }

    double Centre2(const double* q) const noexcept { return FromCentre(q).squaredNorm(); }

    // A lower bound on the squared distance from q to any sample in the box, up to kStretch2.
    double Gap2(const double* q) const noexcept {
      const Eigen::Vector3d d = FromCentre(q);
      double sum = 0;
      for (int k = 0; k < 3; ++k) {
        const double along = static_cast<double>(axes[3 * k]) * d[0] +
                             static_cast<double>(axes[3 * k + 1]) * d[1] +
                             static_cast<double>(axes[3 * k + 2]) * d[2];
        const double out = std::abs(along) - static_cast<double>(half[k]);
        if (out > 0) sum += out * out;
      }
      return sum;
    }
  };

  std::vector<Sample> samples;          // leaf by leaf
  std::vector<Node> nodes;              // depth first
  std::vector<std::uint32_t> position;  // indexed position of each input point, or kNone

  // The build's scratch, freed when it is done; a node's split uses its own range of both.
  struct Keyed {
    double along;
    std::uint32_t sample;
  };
  std::vector<Keyed> keyed;
  std::vector<Sample> spare;

  static std::uint32_t NodeCount(std::uint32_t count) {
    if (count <= kLeafMost) return 1;
    return 1 + NodeCount(count / 2) + NodeCount(count - count / 2);
  }

  // The box of samples [begin, end) into `node`; its major axis first.
  void Fit(Node* node, std::uint32_t begin, std::uint32_t end) const {
    const std::uint32_t count = end - begin;
    const std::uint32_t stride =
        std::max<std::uint32_t>(1, count / static_cast<std::uint32_t>(kAxisSamples));
    Eigen::Vector3d mean = Eigen::Vector3d::Zero();
    double taken = 0;
    for (std::uint32_t i = begin; i < end; i += stride, ++taken) {
      mean += Eigen::Vector3d(samples[i].x, samples[i].y, samples[i].z);
    }
    mean /= taken;
    Eigen::Matrix3d scatter = Eigen::Matrix3d::Zero();
    for (std::uint32_t i = begin; i < end; i += stride) {
      const Eigen::Vector3d d = Eigen::Vector3d(samples[i].x, samples[i].y, samples[i].z) - mean;
      scatter.noalias() += d * d.transpose();
    }
    Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d> solver;
    solver.computeDirect(scatter);  // eigenvalues ascending
    // computeDirect's vectors may be far from orthogonal where eigenvalues (nearly) repeat: make
    // the frame orthonormal (any frame bounds correctly; the principal one bounds tightly).
    Eigen::Vector3d major = solver.eigenvectors().col(2), middle = solver.eigenvectors().col(1);
    if (!major.allFinite() || major.norm() < 0.5) major = Eigen::Vector3d::UnitX();
    major.normalize();
    middle -= middle.dot(major) * major;
    if (middle.allFinite() && middle.norm() >= 0.5) {
      middle.normalize();
    } else {
      middle = major.unitOrthogonal();
    }
    const Eigen::Vector3d minor = major.cross(middle);
    Eigen::Matrix3d axes;  // the stored floats, as doubles
    axes.row(0) = major.cast<float>().cast<double>();
    axes.row(1) = middle.cast<float>().cast<double>();
    axes.row(2) = minor.cast<float>().cast<double>();
    Eigen::Vector3d lo = Eigen::Vector3d::Constant(std::numeric_limits<double>::infinity());
    Eigen::Vector3d hi = -lo;
    for (std::uint32_t i = begin; i < end; ++i) {
      const Eigen::Vector3d along =
          axes * Eigen::Vector3d(samples[i].x, samples[i].y, samples[i].z);
      lo = lo.cwiseMin(along);
      hi = hi.cwiseMax(along);
    }
    // The centre is stored in float, which moves it from the box's middle by at most half a
    // float step per coordinate (2^-24 of its size, or the least subnormal): the half extents
    // grow by that shift along each axis, so that the box about the stored centre still holds
    // every sample. (Bounded, not computed back from the stored floats: GCC 12 at -O3 folded
    // that round trip into the unrounded doubles, and the boxes then missed samples far from
    // the origin; the test with a cloud 20 km out caught it.)
    const Eigen::Vector3d mid = axes.transpose() * (0.5 * (lo + hi));
    Eigen::Vector3d shift;
    for (int k = 0; k < 3; ++k) {
      node->centre[k] = static_cast<float>(mid[k]);
      shift[k] = std::abs(mid[k]) * 0x1p-24 + 0x1p-149;
    }
    // The extents about `mid` itself along the stored axes, which are orthonormal only to 1e-7
    // (so axes * mid is not exactly the middle of [lo, hi]); padded for the rounding of the
    // products above and of Gap2's (each below 1e-15 of the coordinates' size), and rounded up
    // to float.
    const Eigen::Vector3d mid_along = axes * mid;
    const double scale = mid.cwiseAbs().maxCoeff() + (hi - lo).maxCoeff() + 1e-3;
    for (int k = 0; k < 3; ++k) {
      for (int j = 0; j < 3; ++j) node->axes[3 * k + j] = static_cast<float>(axes(k, j));
      const double half = std::max(hi[k] - mid_along[k], mid_along[k] - lo[k]) +
                          axes.row(k).cwiseAbs().dot(shift) + 1e-9 * scale;
      float rounded = static_cast<float>(half);
      if (static_cast<double>(rounded) < half) {
        rounded = std::nextafter(rounded, std::numeric_limits<float>::infinity());
      }
      node->half[k] = rounded;
    }
  }

  // Node `index` over samples [begin, end), and its subtree from *next on: its two children
  // side by side (a search reads both), then the first one's subtree, then the second one's.
  void Build(std::uint32_t index, std::uint32_t begin, std::uint32_t end, std::uint32_t* next) {
    Node& node = nodes[index];
    const std::uint32_t middle = Split(&node, begin, end);
    if (middle == begin) return;  // a leaf
    node.link = *next;
    *next += 2;
    Build(node.link, begin, middle, next);
    Build(node.link + 1, middle, end, next);
  }

  // Fits the node; a leaf's link, and `begin`, for a small one; for a larger one, its samples
  // split at the median along its major axis, and the split.
  std::uint32_t Split(Node* node, std::uint32_t begin, std::uint32_t end) {
    Fit(node, begin, end);
    if (end - begin <= kLeafMost) {
      node->link = kLeafBit | (end - begin - 1) << kCountShift | begin;
      return begin;
    }
    const std::uint32_t middle = begin + (end - begin) / 2;
    // The median by each sample's coordinate along the axis, computed once (in a comparison it
    // would be computed about six times a sample), then the samples moved into that order.
    const double a0 = node->axes[0], a1 = node->axes[1], a2 = node->axes[2];
    for (std::uint32_t i = begin; i < end; ++i) {
      keyed[i] = {a0 * samples[i].x + a1 * samples[i].y + a2 * samples[i].z, i};
    }
    std::nth_element(keyed.begin() + begin, keyed.begin() + middle, keyed.begin() + end,
                     [](const Keyed& a, const Keyed& b) { return a.along < b.along; });
    for (std::uint32_t i = begin; i < end; ++i) spare[i] = samples[keyed[i].sample];
    std::copy(spare.begin() + begin, spare.begin() + end, samples.begin() + begin);
    return middle;
  }

  double Distance2(std::uint32_t i, const double* q) const noexcept {
    const double dx = static_cast<double>(samples[i].x) - q[0],
                 dy = static_cast<double>(samples[i].y) - q[1],
                 dz = static_cast<double>(samples[i].z) - q[2];
    return dx * dx + dy * dy + dz * dz;
  }

  // Depth first, the nearer child first; `visit(first, end)` for each leaf whose box is within
  // `bound()` (the current squared distance bound, which the visit may lower).
  template <typename Bound, typename Visit>
  void Search(const double* q, const Bound& bound, const Visit& visit) const noexcept {
    struct Pending {
      std::uint32_t node;
      double gap2;
    };
    // Depth is at most 21 (2^26 samples, leaves of at most 32): one pending node per level.
    Pending stack[40];
    int top = 0;
    std::uint32_t index = 0;
    double gap2 = nodes[0].Gap2(q);
    for (;;) {
      if (gap2 < bound() * kStretch2) {
        const Node& node = nodes[index];
        if (!(node.link & kLeafBit)) {
          const std::uint32_t a = node.link, b = node.link + 1;
          const double gap_a = nodes[a].Gap2(q), gap_b = nodes[b].Gap2(q);
          KEEPOUT_DASSERT(top < 40);
          // Where both boxes hold the query (overlapping boxes, or a query on the samples), the
          // one whose centre is nearer first.
          if (gap_a < gap_b || (gap_a == gap_b && nodes[a].Centre2(q) <= nodes[b].Centre2(q))) {
            stack[top++] = {b, gap_b};
            index = a;
            gap2 = gap_a;
          } else {
            stack[top++] = {a, gap_a};
            index = b;
            gap2 = gap_b;
          }
          continue;
        }
        const std::uint32_t first = node.link & (kMostSamples - 1);
        visit(first, first + ((node.link & ~kLeafBit) >> kCountShift) + 1);
      }
      if (top == 0) return;
      --top;
      index = stack[top].node;
      gap2 = stack[top].gap2;
    }
  }
};

PointSetIndex::PointSetIndex(const std::vector<Eigen::Vector3f>& points, int threads)
    : tree_(std::make_unique<Tree>()) {
  Tree& t = *tree_;
  std::size_t finite = 0;
  for (const Eigen::Vector3f& p : points) finite += p.allFinite();
  if (finite > kMostSamples) {
    throw InputError("a point set of " + std::to_string(finite) +
                     " finite points is more than the index takes (" +
                     std::to_string(kMostSamples) + ")");
  }
  t.samples.reserve(finite);
  for (std::size_t i = 0; i < points.size(); ++i) {
    if (!points[i].allFinite()) continue;
    t.samples.push_back(
        {points[i].x(), points[i].y(), points[i].z(), static_cast<std::uint32_t>(i)});
  }
  const auto count = static_cast<std::uint32_t>(finite);
  if (count > 0) {
    t.nodes.resize(Tree::NodeCount(count));
    t.keyed.resize(count);
    t.spare.resize(count);
    const int workers = finite >= kParallelSamples ? ResolveThreads(threads, 2) : 1;
    std::uint32_t next = 1;
    if (workers >= 2) {
      // The root's split here, its halves side by side; the layout is one thread's: the
      // children at 1 and 2, the first one's descendants from 3, the second one's after them.
      const std::uint32_t middle = t.Split(&t.nodes[0], 0, count);
      t.nodes[0].link = 1;
      std::uint32_t next_left = 3, next_right = 2 + Tree::NodeCount(middle);
      ForEachPart(2, 2, [&](int part, std::size_t, std::size_t) {
        if (part == 0) {
          t.Build(1, 0, middle, &next_left);
        } else {
          t.Build(2, middle, count, &next_right);
        }
      });
      KEEPOUT_DASSERT(next_left == 2 + Tree::NodeCount(middle));
      next = next_right;
    } else {
      t.Build(0, 0, count, &next);
    }
    KEEPOUT_DASSERT(next == t.nodes.size());
    t.keyed = {};
    t.spare = {};
  }
  t.position.assign(points.size(), ClosestPoint::kNone);
  for (std::size_t i = 0; i < t.samples.size(); ++i) {
    t.position[t.samples[i].original] = static_cast<std::uint32_t>(i);
  }
}

PointSetIndex::~PointSetIndex() = default;

std::size_t PointSetIndex::size() const { return tree_->samples.size(); }

std::size_t PointSetIndex::node_count() const { return tree_->nodes.size(); }

ClosestPoint PointSetIndex::Nearest(const Eigen::Vector3d& query,
                                    std::uint32_t hint) const noexcept {
  ClosestPoint answer;
  const Tree& t = *tree_;
  if (t.samples.empty() || !query.allFinite()) return answer;
  const double* q = query.data();
  double best = std::numeric_limits<double>::infinity();
  std::uint32_t winner = ClosestPoint::kNone;
  if (hint < t.position.size() && t.position[hint] != ClosestPoint::kNone) {
    winner = t.position[hint];
    best = t.Distance2(winner, q);
  }
  t.Search(
      q, [&] { return best; },
      [&](std::uint32_t first, std::uint32_t end) {
        for (std::uint32_t i = first; i < end; ++i) {
          const double d2 = t.Distance2(i, q);
          if (d2 < best) {
            best = d2;
            winner = i;
          }
        }
      });
  if (winner == ClosestPoint::kNone) return answer;  // only where every distance overflows
  const Tree::Sample& s = t.samples[winner];
  answer.point = Eigen::Vector3d(s.x, s.y, s.z);
  answer.distance = std::sqrt(best);
  answer.index = s.original;
  return answer;
}

std::size_t PointSetIndex::KNearest(const Eigen::Vector3d& query, std::size_t k,
                                    std::uint32_t* indices, double* distances2) const noexcept {
  const Tree& t = *tree_;
  if (t.samples.empty() || !query.allFinite() || k == 0) return 0;
  const double* q = query.data();
  std::size_t found = 0;
  const auto worst = [&] {
    return found < k ? std::numeric_limits<double>::infinity() : distances2[k - 1];
  };
  t.Search(q, worst, [&](std::uint32_t first, std::uint32_t end) {
    for (std::uint32_t i = first; i < end; ++i) {
      const double d2 = t.Distance2(i, q);
      if (!(d2 < worst())) continue;
      // Insert in order; the k-th, if full, drops out.
      std::size_t at = found < k ? found++ : k - 1;
      for (; at > 0 && distances2[at - 1] > d2; --at) {
        distances2[at] = distances2[at - 1];
        indices[at] = indices[at - 1];
      }
      distances2[at] = d2;
      indices[at] = t.samples[i].original;
    }
  });
  return found;
}

}  // namespace keepout
