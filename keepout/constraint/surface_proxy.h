#pragma once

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
/// Between ticks it keeps a lower bound on the clearance at its position (the signed distance is
/// 1-Lipschitz), so a proxy far from the volume follows its tool point without a query.
/// Real-time safe: no allocation, no exceptions.
class SurfaceProxy {
 public:
  static constexpr int kMaxIterations = 8;

  /// Forgets the position: the next Follow seats it.
  void Reset() noexcept { seated_ = false; }
  bool seated() const noexcept { return seated_; }

  /// Puts the proxy at the nearest exterior point of x: x itself if outside, else the closest
  /// point on the grown boundary (for a new or moved volume).
  void Seat(const SafetyVolume& volume, const Eigen::Vector3d& x_C, double offset_m) noexcept;

  /// Moves the proxy towards x without crossing the boundary. Seats it if it is not seated.
  void Follow(const SafetyVolume& volume, const Eigen::Vector3d& x_C, double offset_m) noexcept;

  /// Queries the clearance at the proxy (the grown volume's signed distance there: 0 in
  /// contact) so that the bound is exact; returns it (+inf where there is no surface).
  double RefreshClearance(const SafetyVolume& volume, double offset_m) noexcept;

  const Eigen::Vector3d& position() const noexcept { return p_C_; }
  /// A lower bound on the grown volume's signed distance at the proxy (0 in contact).
  double clearance_bound() const noexcept { return bound_m_; }
  /// True when the last RefreshClearance or query left the bound exact.
  bool clearance_exact() const noexcept { return exact_; }

 private:
  Eigen::Vector3d p_C_{0, 0, 0};
  Eigen::Vector3d entry_n_C_{0, 0, -1};  // the normal of the face the tool came in through
  bool in_contact_ = false;              // the tool point is inside since it came in
  double bound_m_ = 0;
  bool exact_ = false;
  bool seated_ = false;
};

}  // namespace keepout
