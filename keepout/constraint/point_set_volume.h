#pragma once

#include <cstdint>
#include <memory>
#include <vector>

#include <Eigen/Core>

#include "keepout/cloud/point_cloud.h"
#include "keepout/constraint/safety_volume.h"
#include "keepout/proximity/point_set_index.h"

namespace keepout {

/// A safety volume made of the selected surface points (the thesis's real-time choice).
///
/// Built once, off the haptic thread: each sample gets a normal by local PCA (its nearest
/// neighbours' smallest principal direction), oriented towards the camera, and a local sample
/// spacing. A query, real-time safe, blends the tangent planes of the nearest samples: the closest
/// point c lies on the surface the samples describe, not on a sample, so a flat patch pushes
/// straight along its normal and does not feel bumpy at the sample spacing. Past the edge of the
/// patch (the tool's foot on the tangent plane farther than `edge_factor` spacings from the
/// nearest sample) there is no surface: the query says so with d = +inf, and no force follows.
class PointSetVolume final : public SafetyVolume {
 public:
  static constexpr int kNormalNeighbours = 12;  ///< samples in each PCA
  static constexpr int kQueryNeighbours = 6;    ///< tangent planes blended per query
  static constexpr double kDefaultEdgeFactor = 2.0;

  /// @param camera_origin_C normals point towards it (the camera centre, usually 0).
  /// @param normals_C normals to use instead of estimating them (empty: estimate); they are
  ///        normalised and flipped to face the camera.
  /// @throws InputError if fewer than kNormalNeighbours finite points remain, or normals_C is
  ///         neither empty nor one per point.
  PointSetVolume(const std::vector<Eigen::Vector3f>& points_C,
                 const Eigen::Vector3d& camera_origin_C = Eigen::Vector3d::Zero(),
                 double edge_factor = kDefaultEdgeFactor,
                 const std::vector<Eigen::Vector3f>& normals_C = {});

  /// The fast path from a lasso to a volume (draw-to-feel): the selected pixels of an organised
  /// cloud. Each normal is the PCA of the valid pixels in the 5 x 5 window around it (selected
  /// or not: the surface goes on past the lasso), leaving out neighbours across a depth jump
  /// (more than `max_jump` x depth per pixel step); the spacing is the mean distance to the
  /// 8-neighbours kept. No neighbour search, and `threads` threads share the rows.
  /// @throws InputError if the cloud is not organised, an index is out of range, or fewer than
  ///         kNormalNeighbours selected points are valid.
  static std::unique_ptr<PointSetVolume> FromOrganisedSelection(
      const PointCloud& cloud, const std::vector<std::uint32_t>& indices,
      const Eigen::Vector3d& camera_origin_C = Eigen::Vector3d::Zero(),
      double edge_factor = kDefaultEdgeFactor, int threads = 2, double max_jump = 0.02);

  /// c, n and d for tool tip x. Allocates nothing, throws nothing; a non-finite x, or an x past
  /// the patch's edge, gives d = +inf (outside every volume).
  SurfaceQuery Query(const Eigen::Vector3d& x_C) const noexcept override;

  /// The estimated normal and spacing of input point i (NaN for a non-finite input point).
  const Eigen::Vector3d& normal(std::size_t i) const { return normals_[i]; }
  double spacing(std::size_t i) const { return spacing_[i]; }
  std::size_t size() const { return index_.size(); }

 private:
  struct Estimated {};  // normals and spacing given, already oriented
  PointSetVolume(Estimated, const std::vector<Eigen::Vector3f>& points_C,
                 std::vector<Eigen::Vector3d> normals, std::vector<double> spacing,
                 double edge_factor);

  std::vector<Eigen::Vector3d> points_;  // input order, in double
  std::vector<Eigen::Vector3d> normals_;
  std::vector<double> spacing_;
  PointSetIndex index_;
  double edge_factor_;
};

}  // namespace keepout
