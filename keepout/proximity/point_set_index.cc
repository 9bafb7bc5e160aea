#include "keepout/proximity/point_set_index.h"

#include <cmath>

#include <nanoflann.hpp>

namespace keepout {

struct PointSetIndex::Tree {
  // nanoflann's dataset adaptor: the points, read in place.
  struct Points {
    std::vector<Eigen::Vector3d> xyz;
    std::size_t kdtree_get_point_count() const { return xyz.size(); }
    double kdtree_get_pt(std::size_t i, std::size_t dim) const {
      return xyz[i][static_cast<Eigen::Index>(dim)];
    }
    template <class Box>
    bool kdtree_get_bbox(Box&) const {
      return false;
    }
  };
  using KdTree = nanoflann::KDTreeSingleIndexAdaptor<nanoflann::L2_Simple_Adaptor<double, Points>,
                                                     Points, 3, std::uint32_t>;

  Points points;
  std::vector<std::uint32_t> original;  // input index of each indexed point
  std::unique_ptr<KdTree> tree;
};

PointSetIndex::PointSetIndex(const std::vector<Eigen::Vector3f>& points)
    : tree_(std::make_unique<Tree>()) {
  tree_->points.xyz.reserve(points.size());
  for (std::size_t i = 0; i < points.size(); ++i) {
    if (!points[i].allFinite()) continue;
    tree_->points.xyz.push_back(points[i].cast<double>());
    tree_->original.push_back(static_cast<std::uint32_t>(i));
  }
  if (!tree_->points.xyz.empty()) {
    // The constructor of nanoflann 1.4 builds the index.
    tree_->tree = std::make_unique<Tree::KdTree>(3, tree_->points,
                                                 nanoflann::KDTreeSingleIndexAdaptorParams(10));
  }
}

PointSetIndex::~PointSetIndex() = default;

std::size_t PointSetIndex::size() const { return tree_->points.xyz.size(); }

ClosestPoint PointSetIndex::Nearest(const Eigen::Vector3d& query) const noexcept {
  ClosestPoint answer;
  if (!tree_->tree || !query.allFinite()) return answer;
  std::uint32_t index = 0;
  double distance2 = 0;
  nanoflann::KNNResultSet<double, std::uint32_t> result(1);
  result.init(&index, &distance2);
  try {
    // Throws only for an index that was never built, which the constructor rules out; the catch
    // keeps the noexcept promise structural (and costs nothing when nothing is thrown).
    tree_->tree->findNeighbors(result, query.data(), nanoflann::SearchParams());
  } catch (...) {
    return answer;
  }
  if (result.size() == 0) return answer;
  answer.point = tree_->points.xyz[index];
  answer.distance = std::sqrt(distance2);
  answer.index = tree_->original[index];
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
