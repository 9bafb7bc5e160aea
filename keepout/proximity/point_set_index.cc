#include "keepout/proximity/point_set_index.h"

#include <cmath>
#include <limits>

#include <nanoflann.hpp>

namespace keepout {

struct PointSetIndex::Tree {
  // nanoflann's dataset adaptor: the points, read in place. They stay floats (half the memory
  // to stream); nanoflann's L2 adaptor widens each coordinate to double before subtracting, so
  // every distance is the double-precision one brute force computes.
  struct Points {
    std::vector<Eigen::Vector3f> xyz;
    std::size_t kdtree_get_point_count() const { return xyz.size(); }
    double kdtree_get_pt(std::size_t i, std::size_t dim) const {
      return static_cast<double>(xyz[i][static_cast<Eigen::Index>(dim)]);
    }
    template <class Box>
    bool kdtree_get_bbox(Box&) const {
      return false;
    }
  };
  using KdTree = nanoflann::KDTreeSingleIndexAdaptor<nanoflann::L2_Simple_Adaptor<double, Points>,
                                                     Points, 3, std::uint32_t>;

  // nanoflann's result set for one nearest neighbour that may start from a known bound.
  struct Best {
    double distance2 = std::numeric_limits<double>::infinity();
    std::uint32_t index = ClosestPoint::kNone;
    double worstDist() const { return distance2; }
    bool addPoint(double d2, std::uint32_t i) {
      if (d2 < distance2) {
        distance2 = d2;
        index = i;
      }
      return true;
    }
    bool full() const { return true; }
  };

  Points points;                        // in the tree's order: leaf by leaf
  std::vector<std::uint32_t> original;  // input index of each indexed point
  std::vector<std::uint32_t> position;  // indexed position of each input point, or kNone
  std::unique_ptr<KdTree> tree;
};

PointSetIndex::PointSetIndex(const std::vector<Eigen::Vector3f>& points)
    : tree_(std::make_unique<Tree>()) {
  tree_->points.xyz.reserve(points.size());
  for (std::size_t i = 0; i < points.size(); ++i) {
    if (!points[i].allFinite()) continue;
    tree_->points.xyz.push_back(points[i]);
    tree_->original.push_back(static_cast<std::uint32_t>(i));
  }
  if (!tree_->points.xyz.empty()) {
    // The constructor of nanoflann 1.4 builds the index.
    tree_->tree = std::make_unique<Tree::KdTree>(3, tree_->points,
                                                 nanoflann::KDTreeSingleIndexAdaptorParams(10));
    // Store the points in the order the leaves list them (nanoflann's public vAcc), so that a
    // leaf's points are read contiguously; vAcc then becomes the identity.
    std::vector<std::uint32_t>& order = tree_->tree->vAcc;
    std::vector<Eigen::Vector3f> xyz(order.size());
    std::vector<std::uint32_t> original(order.size());
    for (std::size_t i = 0; i < order.size(); ++i) {
      xyz[i] = tree_->points.xyz[order[i]];
      original[i] = tree_->original[order[i]];
      order[i] = static_cast<std::uint32_t>(i);
    }
    tree_->points.xyz = std::move(xyz);
    tree_->original = std::move(original);
  }
  tree_->position.assign(points.size(), ClosestPoint::kNone);
  for (std::size_t i = 0; i < tree_->original.size(); ++i) {
    tree_->position[tree_->original[i]] = static_cast<std::uint32_t>(i);
  }
}

PointSetIndex::~PointSetIndex() = default;

std::size_t PointSetIndex::size() const { return tree_->points.xyz.size(); }

ClosestPoint PointSetIndex::Nearest(const Eigen::Vector3d& query,
                                    std::uint32_t hint) const noexcept {
  ClosestPoint answer;
  if (!tree_->tree || !query.allFinite()) return answer;
  Tree::Best result;
  if (hint < tree_->position.size() && tree_->position[hint] != ClosestPoint::kNone) {
    result.index = tree_->position[hint];
    // The very sum nanoflann forms, so that the hint and an equal sample compare alike.
    result.distance2 = tree_->tree->distance.evalMetric(query.data(), result.index, 3);
  }
  try {
    // Throws only for an index that was never built, which the constructor rules out; the catch
    // keeps the noexcept promise structural (and costs nothing when nothing is thrown).
    tree_->tree->findNeighbors(result, query.data(), nanoflann::SearchParams());
  } catch (...) {
    return answer;
  }
  if (result.index == ClosestPoint::kNone) return answer;  // only for a query at infinity
  answer.point = tree_->points.xyz[result.index].cast<double>();
  answer.distance = std::sqrt(result.distance2);
  answer.index = tree_->original[result.index];
  return answer;
}

std::size_t PointSetIndex::KNearest(const Eigen::Vector3d& query, std::size_t k,
                                    std::uint32_t* indices, double* distances2) const noexcept {
  if (!tree_->tree || !query.allFinite() || k == 0) return 0;
  nanoflann::KNNResultSet<double, std::uint32_t> result(k);
  result.init(indices, distances2);
  try {
    tree_->tree->findNeighbors(result, query.data(), nanoflann::SearchParams());
  } catch (...) {
    return 0;
  }
  const std::size_t found = result.size();
  for (std::size_t i = 0; i < found; ++i) indices[i] = tree_->original[indices[i]];
  return found;
}

}  // namespace keepout
