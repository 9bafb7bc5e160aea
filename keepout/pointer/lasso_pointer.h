#pragma once

#include <optional>
#include <string>
#include <string_view>
#include <vector>

#include <Eigen/Core>

#include "keepout/pointer/master_workspace.h"
#include "keepout/selection/lasso.h"

namespace keepout {

struct PointerConfig {
  MasterWorkspace workspace = MasterWorkspace::LeftMtm();
  int image_width = 640;
  int image_height = 480;
  bool y_up = true;    ///< +y of the master moves the pointer up the image
  bool x_left = true;  ///< +x of the master moves the pointer left (HRSV: x to the operator's left)
  /// Gripper hysteresis (rad): it closes below `close_below_rad` and opens again only above
  /// `open_above_rad`, so a hand hovering at the threshold does not stutter strokes.
  double close_below_rad = 0.25;
  double open_above_rad = 0.45;
  /// A new lasso vertex is kept once the pointer is this far (px) from the last one.
  double min_vertex_spacing_px = 2.0;
  double min_lasso_area_px2 = Lasso::kDefaultMinAreaPx2;

  /// @throws InputError naming the bad setting as the node config does
  ///        (pointer.gripper_close_below_rad, pointer.workspace, ...).
  void Validate(std::string_view where = "pointer") const;
};

/// One reading of the master arm.
struct MasterSample {
  double time_s = 0;             ///< must increase from sample to sample
  Eigen::Vector3d p_M{0, 0, 0};  ///< master tip in the MTM base frame (m)
  double gripper_rad = 1.0;      ///< gripper opening angle
  bool clutch = false;           ///< clutch pedal pressed
};

enum class PointerEvent {
  kNone,
  kStrokeStarted,  ///< the gripper closed: drawing
  kLassoClosed,    ///< the gripper opened: `lasso` holds the closed polygon
  kLassoRejected,  ///< the gripper opened on a degenerate stroke: `reason` says why
  kSampleIgnored,  ///< a non-finite or out-of-order sample: the pointer held still
};

struct PointerUpdate {
  PointerEvent event = PointerEvent::kNone;
  Eigen::Vector2d pixel{0, 0};  ///< where the pointer is now
  bool drawing = false;         ///< a stroke is open: force feedback and tool motion are off
  std::optional<Lasso> lasso;
  std::string reason;
};

/// The surgeon's pointer (thesis §3.4.1, appendix A.2–A.3) and the lasso it draws.
///
/// The first sample places the pointer through the workspace map; after that it moves like a
/// mouse: each hand displacement moves it by the same linear map, it stops at the image border
/// (motion beyond it is dropped), and while the clutch pedal is pressed it stays frozen while
/// the hand repositions. Closing the gripper starts a stroke, which keeps vertices at a minimum
/// spacing; opening it closes the lasso back to its first vertex.
class LassoPointer {
 public:
  /// @throws InputError for a bad configuration.
  explicit LassoPointer(const PointerConfig& config);

  PointerUpdate Update(const MasterSample& sample);

  const Eigen::Vector2d& pixel() const { return pixel_; }
  bool drawing() const { return drawing_; }
  /// The open stroke's vertices (for the overlay), empty when not drawing.
  const std::vector<Eigen::Vector2d>& stroke() const { return stroke_; }
  const PointerConfig& config() const { return config_; }

 private:
  Eigen::Vector2d Clamp(const Eigen::Vector2d& pixel) const;

  PointerConfig config_;
  Eigen::Vector2d pixel_per_m_;  // d(pixel)/d(hand) per axis
  bool placed_ = false;
  double last_time_s_ = 0;
  Eigen::Vector3d last_p_M_{0, 0, 0};
  Eigen::Vector2d pixel_{0, 0};
  bool gripper_closed_ = false;
  bool drawing_ = false;
  std::vector<Eigen::Vector2d> stroke_;
};

}  // namespace keepout
