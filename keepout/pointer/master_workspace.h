#pragma once

#include <string_view>

#include <Eigen/Core>

namespace keepout {

/// The part of a master arm's workspace that maps onto the image (thesis §3.4.1): x and y of the
/// master tip in the frame its poses come in (M), metres; z is ignored.
///
/// On a dVRK 2.x console, MTM poses (measured_cp) are in the console's HRSV frame: x to the
/// operator's left, y up, z away from the operator. The thesis measured its ranges in a frame
/// whose x points to the operator's right (Fig. 3.19: the left arm's range lies at smaller x than
/// the right arm's); LeftMtm() and RightMtm() are those ranges restated in HRSV (x mirrored),
/// ThesisLeftMtm() and ThesisRightMtm() the thesis's own numbers.
struct MasterWorkspace {
  double x_min_m = -0.10, x_max_m = 0.22;
  double y_min_m = -0.03, y_max_m = 0.16;

  /// The thesis's measured ranges (§3.4.1), in its frame (x to the operator's right).
  static MasterWorkspace ThesisLeftMtm() { return {-0.22, 0.10, -0.03, 0.16}; }
  static MasterWorkspace ThesisRightMtm() { return {0.04, 0.36, -0.03, 0.16}; }
  /// The same ranges in HRSV (x to the operator's left): x mirrored, y kept.
  static MasterWorkspace LeftMtm() { return ThesisLeftMtm().MirroredX(); }
  static MasterWorkspace RightMtm() { return ThesisRightMtm().MirroredX(); }
  MasterWorkspace MirroredX() const { return {-x_max_m, -x_min_m, y_min_m, y_max_m}; }

  /// @throws InputError unless both ranges are finite with min < max.
  /// @throws InputError naming the bad limit (WHERE: its x and y ranges).
  void Validate(std::string_view where = "pointer.workspace") const;

  /// Thesis appendix A.2: the linear map of [min, max] onto [-1, 1] per axis (not clamped).
  Eigen::Vector2d Normalise(const Eigen::Vector3d& p_M) const;
};

/// Thesis appendix A.3, with pixel centres: normalised [-1, 1]² onto u in [0, W-1] and v in
/// [0, H-1]. With `y_up`, +1 in y is the top row (v = 0): moving the hand up moves the pointer up.
/// With `x_left`, +1 in x is the left column (u = 0): in HRSV, whose x points to the operator's
/// left, moving the hand right moves the pointer right.
Eigen::Vector2d NormalisedToPixel(const Eigen::Vector2d& normalised, int width, int height,
                                  bool y_up, bool x_left);

}  // namespace keepout
