#pragma once

#include <chrono>
#include <cstdint>
#include <functional>
#include <memory>
#include <optional>
#include <string>
#include <string_view>
#include <vector>

#include <Eigen/Core>
#include <Eigen/Geometry>
#include <opencv2/core.hpp>

#include "keepout/camera/camera_model.h"
#include "keepout/cloud/point_cloud.h"
#include "keepout/console/pedal.h"
#include "keepout/constraint/keep_out_solid.h"
#include "keepout/constraint/safety_volume.h"
#include "keepout/pointer/lasso_pointer.h"
#include "keepout/selection/lasso.h"

namespace keepout {

/// What the console is doing (thesis Fig. 3.18), as /keepout/state reports it.
enum class ConsoleState {
  kIdle,     ///< no safety area: no force
  kDrawing,  ///< pointer mode: the master moves the pointer and draws; no force
  kArmed,    ///< a safety area is in the haptic loop
  kFault,    ///< armed, but the tool's pose stream is not trusted: the loop holds zero force
};
const char* ConsoleStateName(ConsoleState state);

struct ConsoleConfig {
  PointerConfig pointer;  ///< workspace, gripper hysteresis; the image size comes from the cloud
  double double_tap_s = 0.5;  ///< two camera-pedal presses within this clear an area
  /// The camera pedal held this long, with the camera still, clears every area.
  double long_press_s = 1.0;
  /// Each closed lasso adds an area, up to this many (a lasso beyond is refused); 1: each new
  /// area replaces the last.
  int max_areas = 8;
  /// Follow a moving camera (an ECM whose pose arrives, with the tool's poses in the camera's
  /// current frame): each cloud is paired with the camera's pose when it arrived (AreaJob::X_WC),
  /// each area is placed in the patient-fixed frame W by it (SafetyArea::X_WA, a PlacedVolume),
  /// and the haptic loop maps the tool into W (HapticConfig::track_camera). The camera may then
  /// move with the area armed. Without a fresh camera pose (max_camera_pose_age_s) the rules
  /// below for a camera that is not followed apply to the camera pedal.
  bool track_camera = false;
  double max_camera_pose_age_s = 0.1;
  /// An area that is not followed is drawn in the camera frame of one instant: with an ECM (the
  /// camera pedal moves it), a press of the camera pedal clears the area. false (a fixed
  /// camera): only a double tap clears it.
  bool camera_pedal_clears = true;
  /// Not followed: a camera pose (OnCameraPose) further than this from where it was when the
  /// area's lasso closed clears the area, whatever moved it. Followed: a lasso is refused if the
  /// camera moved more than this while it was drawn, or since its cloud arrived.
  double camera_motion_m = 0.001;
  double camera_motion_rad = 0.5 * 3.14159265358979323846 / 180;  // (ros/ is C++17)
  double max_cloud_age_s = 1.0;  ///< a lasso that closes on an older cloud is refused
  int build_threads = 2;         ///< threads that build the volume
  KeepOutSolidParams solid;      ///< the keep-out solid behind the drawn area (thickness)

  /// @throws InputError naming the bad setting as the node config does (pointer.double_tap_s,
  ///        pointer.build_threads, ...).
  void Validate(std::string_view where = "pointer") const;
};

/// The latest cloud from the stereo camera and the camera its pixels belong to (for an organised
/// cloud from stereo_image_proc: the rectified left camera).
struct CloudFrame {
  PointCloud cloud;
  CameraModel camera;
  double time_s = 0;  ///< when it arrived, in the session's clock
  /// Set when the cloud is computed only for a closing lasso (stereo images in: matching every
  /// frame would spend the haptic loop's cores); `cloud` is then empty. Called off the session's
  /// thread, one call at a time.
  std::function<PointCloud()> deferred;
  /// The left image the cloud belongs to, 8-bit grey, when the console follows the tissue
  /// (LiveConsoleConfig::follow_tissue): what an area's tracker finds it in. Empty otherwise.
  cv::Mat grey;
  /// When it reached the console, on the machine's monotonic clock: how long its followed areas
  /// took to be live again (LiveConsole::FollowLatency) is measured from here.
  std::chrono::steady_clock::time_point arrived{};
  /// The camera's pose in the patient frame W when the frame arrived, when the area follows the
  /// camera (ConsoleConfig::track_camera) and a fresh one was there: a followed area is placed
  /// in W by it (LiveConsole). Unset otherwise.
  std::optional<Eigen::Isometry3d> X_WC;
};

/// A followed area found again in a new frame: rebuilt from that frame inside the tracked lasso,
/// it replaces the area (LiveConsole's tissue following).
struct AreaRefresh {
  std::uint64_t key = 0;  ///< which followed area (LiveConsole's key, not the session's index)
  Lasso lasso;            ///< where the area is in the frame's image
  /// The tissue's rigid motion in the camera frame from the frame the area was drawn on to this
  /// one, where it was fitted (LiveConsoleConfig::follow_rigid).
  std::optional<Eigen::Isometry3d> X_first;
};

/// A lasso that closed, to be turned into a safety area off the session's thread.
struct AreaJob {
  std::uint64_t id = 0;
  Lasso lasso;
  std::shared_ptr<const CloudFrame> frame;
  /// The camera's pose in the patient frame when the frame arrived, when the area follows the
  /// camera (ConsoleConfig::track_camera): the area is placed by it.
  std::optional<Eigen::Isometry3d> X_WC;
  /// Not empty: a refresh of followed areas from `frame` (id 0, no lasso of its own), not a new
  /// area.
  std::vector<AreaRefresh> refresh;
};

/// A safety area ready for the haptic loop.
struct SafetyArea {
  std::shared_ptr<const SafetyVolume> volume;  ///< the closed keep-out solid (DESIGN §2)
  std::size_t triangles = 0;                   ///< of the solid's boundary
  std::vector<std::uint32_t> selected;         ///< the cloud's indices inside the lasso
  std::vector<Eigen::Vector3d> points_C;       ///< the selected surface points (overlay, RViz)
  std::vector<Eigen::Vector3d> lasso_C;        ///< the lasso's vertices lifted onto the cloud
  std::vector<Eigen::Vector2d> lasso_px;       ///< the lasso as drawn, in its cloud's image
  std::string summary;                         ///< one line: how many points, from which cloud
  /// The camera that saw the cloud, in the patient frame, when the area follows the camera
  /// (then `volume` is a PlacedVolume in W, and points_C and lasso_C are in that camera's frame
  /// A: X_CA = X_WC⁻¹ X_WA brings them into the current camera's). Unset: all in the camera
  /// frame.
  std::optional<Eigen::Isometry3d> X_WA;
};

/// Pixels of the frame's image lifted onto the tissue: the organised cloud's point at each pixel,
/// or, where it has none (or the cloud is unorganised), the ray through it at the cloud's median
/// depth. Pixels that cannot be lifted (an all-NaN cloud) are left out.
std::vector<Eigen::Vector3d> LiftOntoCloud(const PointCloud& cloud, const CameraModel& camera,
                                           const std::vector<Eigen::Vector2d>& pixels);

/// What a closed lasso gave: an area, or why there is none. A lasso around nothing is an outcome
/// the surgeon is told about, not an error.
struct AreaOutcome {
  std::shared_ptr<const SafetyArea> area;  ///< null: refused
  std::string refusal;  ///< why not (nothing inside the lasso, too few points, no cloud yet)
  explicit operator bool() const { return area != nullptr; }
};

/// Selection and volume for a closed lasso: SelectPoints on the job's cloud (computed first if
/// it is deferred), then the closed keep-out solid behind the selected surface
/// (KeepOutSolidMesh for an organised cloud, KeepOutSolidMeshFromPoints for an unorganised one)
/// as a MeshVolume. Milliseconds; never on the haptic thread.
/// @return the area, or the refusal saying why there is none (nothing inside the lasso, too few
///         points, a lasso outside the image, no cloud yet).
AreaOutcome BuildSafetyArea(const AreaJob& job, int threads, const KeepOutSolidParams& solid = {});

/// The console's state machine (thesis Fig. 3.18), free of any middleware so that the ROS node
/// and the offline replay run exactly the same logic.
///
/// - A press of the pointer pedal (the dVRK's COAG) enters pointer mode; the force is off. The
///   master moves the pointer like a mouse (the clutch freezes it); closing the gripper draws;
///   opening it closes the lasso, and OnMaster returns an AreaJob for the latest cloud. When it
///   is built (OnAreaBuilt) the area is armed. Another press leaves pointer mode without a new
///   area.
/// - Each area built is added to those armed (up to max_areas; with max_areas 1 it replaces the
///   last): the haptic loop holds their union (UnionVolume), reason() lists them.
/// - A lasso that is rejected, or whose area cannot be built, keeps the areas there are and
///   says why in reason().
/// - Two presses of the camera pedal within double_tap_s clear one area: in pointer mode with
///   the pointer inside an area's outline, that area (pointer mode goes on); otherwise the
///   newest. The camera pedal held for long_press_s without the camera moving clears them all.
///   With camera_pedal_clears (an ECM that is not followed), one press clears them all, since
///   the camera may then move.
/// - A camera pose (OnCameraPose: the ECM's) that moved more than camera_motion_m or
///   camera_motion_rad from the one when the area's lasso closed clears the area, unless the
///   area follows the camera (track_camera): then the area stays on the anatomy as the camera
///   moves, one press of the camera pedal clears it only when no fresh camera pose arrives, and
///   a lasso is refused when the camera moved while it was drawn (or since its cloud).
/// - SetToolFault() reports the haptic loop's view of the tool's pose stream, SetMasterFault()
///   why the master cannot take a force (the arm disabled, the teleoperation not following):
///   armed becomes fault and back.
///
/// Not thread-safe: the caller serialises calls. Times are seconds on one increasing clock.
class ConsoleSession {
 public:
  /// @throws InputError for a bad configuration.
  explicit ConsoleSession(const ConsoleConfig& config);

  /// A pedal message from any front end. A tap of the pointer or camera pedal is a press and its
  /// release at t; a tap of the clutch leaves it released (the clutch acts only while held).
  void OnPedal(Pedal pedal, PedalEvent event, double t);
  void OnPointerPedal(bool pressed, double t);
  void OnClutch(bool pressed) { clutch_ = pressed; }
  void OnCameraPedal(bool pressed, double t);
  /// The camera's pose in a fixed base W (from the ECM's measured_cp): non-finite ones are
  /// ignored.
  void OnCameraPose(double t, const Eigen::Isometry3d& X_WC);
  /// The latest camera pose if it is no older than max_camera_pose_age_s at t.
  std::optional<Eigen::Isometry3d> FreshCameraPose(double t) const;
  void OnGripper(double angle_rad) { gripper_rad_ = angle_rad; }
  /// The master's position in its base frame. Returns a job when a lasso closed.
  std::optional<AreaJob> OnMaster(double t, const Eigen::Vector3d& p_M);
  /// The latest cloud (a null frame is ignored: the last one stays).
  void OnCloud(std::shared_ptr<const CloudFrame> frame);
  /// The job's area: armed, unless the job is no longer current (pointer mode was re-entered).
  void OnAreaBuilt(std::uint64_t job_id, std::shared_ptr<const SafetyArea> area);
  void OnAreaFailed(std::uint64_t job_id, const std::string& reason);
  /// OnAreaBuilt or OnAreaFailed, as the outcome says.
  void OnAreaOutcome(std::uint64_t job_id, AreaOutcome outcome);
  /// Puts `area` where `old` was (a followed area rebuilt in a new frame), keeping the state and
  /// its reason: the loop's union changes (volume()), revision() does not. False, and nothing
  /// changes, if `old` is no longer an area (cleared meanwhile) or while drawing.
  bool ReplaceArea(const SafetyArea* old, std::shared_ptr<const SafetyArea> area);
  /// Clears `area` (if it is still there) and says why.
  void DropArea(const SafetyArea* area, std::string reason);
  /// `area`'s number as reason() counts them (1 for the oldest), 0 if it is not an area.
  std::size_t AreaNumber(const SafetyArea* area) const;
  /// Says something about the areas without changing them (a followed area lost for a moment):
  /// reason() becomes `note`, then the list of armed areas.
  void Note(const std::string& note);

  /// nullopt: the tool's stream is fine; otherwise why the loop does not trust it.
  void SetToolFault(const std::optional<std::string>& reason);
  /// nullopt: the master can take the force; otherwise why not (no force is sent to it).
  void SetMasterFault(const std::optional<std::string>& reason);

  ConsoleState state() const;
  const std::string& reason() const { return reason_; }
  /// The newest armed area, or null (none, drawing, a build pending).
  std::shared_ptr<const SafetyArea> area() const {
    return drawing() || areas_.empty() ? nullptr : areas_.back();
  }
  /// Every area, oldest first, also while drawing (the overlay shows what is protected, and
  /// the pointer picks one to clear); the loop holds none of them while drawing.
  const std::vector<std::shared_ptr<const SafetyArea>>& areas() const { return areas_; }
  /// The volume the haptic loop should hold now: the union of the areas (null: zero force,
  /// also while drawing). The same pointer until the areas change.
  std::shared_ptr<const SafetyVolume> volume() const { return drawing() ? nullptr : volume_; }
  bool drawing() const { return pointer_.has_value() || pending_job_ != 0; }
  /// The pointer in pointer mode (pixel, open stroke), else null.
  const LassoPointer* pointer() const { return pointer_ ? &*pointer_ : nullptr; }
  const std::shared_ptr<const CloudFrame>& cloud() const { return cloud_; }
  /// Bumped on every change of state(), reason() or area(): republish when it moves.
  std::uint64_t revision() const { return revision_; }

 private:
  void Changed(std::string reason);
  void Clear(std::string reason);
  /// Removes area i; pointer mode, if on, goes on.
  void ClearArea(std::size_t i, std::string reason);
  /// areas_ changed: the union for the loop.
  void AreasChanged();
  /// The areas, one by one: "[1] summary [2] summary" (one area: its summary).
  std::string AreasText() const;
  /// The area whose outline holds the pointer (in pointer mode), as the camera sees it at t.
  std::optional<std::size_t> PointedArea(double t) const;
  void LeavePointerMode(std::string reason);
  /// Why an armed area gives no force now (the tool's fault first), or nullopt.
  std::optional<std::string> ForceOffReason() const;
  /// Sets one of the faults; while armed, the reason says what is wrong now, or `cleared`.
  void SetFault(std::optional<std::string>* slot, const std::optional<std::string>& reason,
                const char* cleared);

  ConsoleConfig config_;
  std::optional<LassoPointer> pointer_;
  std::shared_ptr<const CloudFrame> cloud_;
  std::optional<Eigen::Isometry3d> cloud_camera_pose_;  // fresh when cloud_ arrived (followed)
  std::vector<std::shared_ptr<const SafetyArea>> areas_;
  std::shared_ptr<const SafetyVolume> volume_;  // their union
  std::optional<std::string> tool_fault_, master_fault_;
  std::string reason_ = "no safety area: press the pointer pedal to draw one";
  std::uint64_t revision_ = 1;
  std::uint64_t next_job_ = 1;
  std::uint64_t pending_job_ = 0;
  bool pointer_pedal_ = false;
  bool camera_pedal_ = false;
  double last_camera_press_s_ = -1e300;
  double camera_press_s_ = 0;                           // when the camera pedal went down
  std::optional<Eigen::Isometry3d> camera_press_pose_;  // the camera's pose then
  /// Words for a camera motion beyond camera_motion_m or camera_motion_rad, else nullopt.
  std::optional<std::string> Moved(const Eigen::Isometry3d& from,
                                   const Eigen::Isometry3d& to) const;

  std::optional<Eigen::Isometry3d> camera_pose_;       // the latest
  double camera_pose_s_ = -1e300;                      // its arrival
  std::optional<Eigen::Isometry3d> area_camera_pose_;  // when the first area's lasso closed
  std::optional<Eigen::Isometry3d> stroke_camera_pose_;  // when the lasso's stroke started
  bool clutch_ = false;
  double gripper_rad_ = 1.0;
};

}  // namespace keepout
