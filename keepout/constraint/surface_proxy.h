#pragma once

#include <limits>

#include <Eigen/Core>

#include "keepout/constraint/safety_volume.h"

namespace keepout {

/// The desired point p_d of eq. 3.2 as a proxy (god-object: Zilles & Salisbury 1995): a point that
/// stays on or outside the safety volume grown by `offset` (the wall's margin plus the tool's
/// radius) and follows one tool point each tick without ever crossing the boundary.
///
/// Free, the proxy is the tool point, and so it is whenever the tool point is outside (the
/// constraint is unilateral: no force ever pulls the tool in). When the tool point enters, the proxy stops where the
/// straight path from its last position meets the boundary (sphere tracing on the signed
/// distance, so it cannot jump a thin part), then slides along the faces it touches towards the
/// tool point (the inward part of each step taken out, a step that ends inside projected back on
/// the boundary by the exact closest point). While the tool point stays inside, the proxy keeps
/// to faces whose normal is within 60° of the face it came in through: it slides over the gentle
/// creases of the tissue's mesh but stops at a sharp edge (a wall meeting the top), where a
/// frictionless god-object would slide over (the walls lean with the camera rays, so a sideways
/// push slides up them). So a tool that crosses a wall is pushed back out through that wall,
/// whatever face is nearest, however deep; for a tool barely inside a face the proxy settles on
/// the closest boundary point, as the thesis says.
///
/// Between ticks it keeps a lower bound on the clearance at its position and on the tool point's
/// depth inside (the signed distance is 1-Lipschitz), so a proxy far from the volume follows its
/// tool point without a query, and a tool point deep inside is known to be inside without one.
/// Each query starts from the boundary element the last one found (SafetyVolume::QueryNear).
/// Real-time safe: no allocation, no exceptions.
class SurfaceProxy {
 public:
  static constexpr int kMaxIterations = 8;
  /// The relative slack of the clearance a free proxy finds for its tool point (see
  /// RefreshClearance): a bound it calls exact is at least 1 - s of the clearance.
  static constexpr double kClearanceSlack = 0.02;

  /// Forgets the position: the next Follow seats it.
  void Reset() noexcept {
    seated_ = false;
    in_contact_ = false;
    tool_depth_m_ = tool_queried_depth_m_ = 0;
    hint_ = tool_hint_ = SurfaceQuery::kNoFeature;
    cached_ = false;
  }
  bool seated() const noexcept { return seated_; }

  /// Puts the proxy at the nearest exterior point of x: x itself if outside, else the closest
  /// point on the grown boundary (for a new or moved volume).
  void Seat(const SafetyVolume& volume, const Eigen::Vector3d& x_C, double offset_m) noexcept;

  /// Moves the proxy towards x without crossing the boundary. Seats it if it is not seated.
  /// `known_depth_m`, if > 0, is a lower bound the caller knows on x's depth inside the grown
  /// volume (the depth is 1-Lipschitz: a point of the same rigid jaw at distance s from one
  /// that is D deep is at least D - s deep); with it, or with the proxy's own bound, x is
  /// known to be inside without a query.
  void Follow(const SafetyVolume& volume, const Eigen::Vector3d& x_C, double offset_m,
              double known_depth_m = 0) noexcept;
  /// A lower bound on the depth of the last Follow's tool point inside the grown volume (0: not
  /// known to be inside): exact when it was queried this tick.
  double tool_depth_bound() const noexcept { return tool_depth_m_; }

  /// Queries the clearance at the proxy (the grown volume's signed distance there: 0 in
  /// contact) and returns it (+inf where there is no surface). With a relative slack s the
  /// volume may answer within (1 + s) of the clearance (SafetyVolume::ClearanceNear, asked with
  /// the slack scaled so that it is s of the grown distance, not of the ungrown one); the value
  /// returned, and kept as the bound, is never more than the truth and at least 1 - s of it.
  /// A proxy whose bound is 0 (in contact) gets the exact value.
  double RefreshClearance(const SafetyVolume& volume, double offset_m,
                          double relative_slack = 0) noexcept;

  const Eigen::Vector3d& position() const noexcept { return p_C_; }
  /// The boundary element the proxy was last found at (SurfaceQuery::feature; kNoFeature before
  /// the first query): what SafetyVolume::SurfaceVelocity is asked with.
  std::uint32_t feature() const noexcept { return hint_; }
  /// A lower bound on the grown volume's signed distance at the proxy (0 in contact).
  double clearance_bound() const noexcept { return bound_m_; }
  /// True when the bound was refreshed (RefreshClearance, or a query) since the proxy last moved:
  /// it is then at least 1 - kClearanceSlack of the clearance.
  bool clearance_exact() const noexcept { return exact_; }
  /// True when the bound has fallen by no more than `share` of its value at the last refresh
  /// (the proxy has moved that little since).
  bool clearance_within(double share) const noexcept {
    return exact_ || (refreshed_bound_m_ < kNotRefreshed &&
                      refreshed_bound_m_ - bound_m_ <= share * refreshed_bound_m_);
  }

 private:
  void Move(const SafetyVolume& volume, const Eigen::Vector3d& x_C, double offset_m,
            double known_depth_m) noexcept;
  // For a tool point that was inside: proves with a ball clear of the boundary that x still is.
  bool ProvenDeep(const SafetyVolume& volume, const Eigen::Vector3d& x_C, double offset_m,
                  double moved) noexcept;
  // For a free proxy: proves with a cheap search (a slack) that x is outside and moves there.
  bool ProvenOutside(const SafetyVolume& volume, const Eigen::Vector3d& x_C,
                     double offset_m) noexcept;
  void Remember(const SafetyVolume* volume, double offset_m, bool valid, double g,
                const Eigen::Vector3d& n) noexcept;
  // The grown distance and normal at p_C_: the remembered query, or a new one.
  void QueryAtProxy(const SafetyVolume& volume, double offset_m, double* g,
                    Eigen::Vector3d* n) noexcept;

  Eigen::Vector3d p_C_{0, 0, 0};
  Eigen::Vector3d entry_n_C_{0, 0, -1};  // the normal of the face the tool came in through
  bool in_contact_ = false;              // the tool point is inside since it came in
  double bound_m_ = 0;
  // The bound when it was last refreshed; +inf when the last bound found was not within the slack.
  static constexpr double kNotRefreshed = std::numeric_limits<double>::infinity();
  double refreshed_bound_m_ = 0;
  bool exact_ = false;
  bool seated_ = false;
  // The tool point of the last Follow, and a lower bound on its depth inside (0: not known inside).
  Eigen::Vector3d tool_x_C_{0, 0, 0};
  double tool_depth_m_ = 0;
  // About the tool point's depth, from its last query or ball (ProvenDeep): sizes the next
  // ball. Not a bound.
  double tool_queried_depth_m_ = 0;
  // The features of the last queries near the proxy and near the tool point (search hints).
  std::uint32_t hint_ = SurfaceQuery::kNoFeature;
  std::uint32_t tool_hint_ = SurfaceQuery::kNoFeature;
  // The last query at exactly p_C_ (grown distance and normal), while the proxy has not moved
  // since: for the same volume and offset it is not asked again.
  bool cached_ = false;
  const SafetyVolume* cached_volume_ = nullptr;
  double cached_offset_m_ = 0;
  double cached_g_ = 0;
  Eigen::Vector3d cached_n_C_{0, 0, 1};
};

}  // namespace keepout
