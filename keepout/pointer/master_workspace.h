#pragma once

#include <string_view>

#include <Eigen/Core>

namespace keepout {

/// The part of a master arm's workspace that maps onto the image (thesis §3.4.1): x and y of the
/// master tip in the MTM base frame M, metres; z is ignored.
struct MasterWorkspace {
  double x_min_m = -0.22, x_max_m = 0.10;
  double y_min_m = -0.03, y_max_m = 0.16;

  /// The thesis's measured ranges for the left and right MTM.
  static MasterWorkspace LeftMtm() { return {-0.22, 0.10, -0.03, 0.16}; }
  static MasterWorkspace RightMtm() { return {0.04, 0.36, -0.03, 0.16}; }

  /// @throws InputError unless both ranges are finite with min < max.
  /// @throws InputError naming the bad limit (WHERE: its x and y ranges).
  void Validate(std::string_view where = "pointer.workspace") const;

  /// Thesis appendix A.2: the linear map of [min, max] onto [-1, 1] per axis (not clamped).
  Eigen::Vector2d Normalise(const Eigen::Vector3d& p_M) const;
};

/// Thesis appendix A.3, with pixel centres: normalised [-1, 1]² onto u in [0, W-1] and v in
/// [0, H-1]. With `y_up`, +1 in y is the top row (v = 0): moving the hand up moves the pointer up.
Eigen::Vector2d NormalisedToPixel(const Eigen::Vector2d& normalised, int width, int height,
                                  bool y_up);

}  // namespace keepout
