#pragma once

// The real-time boundary's plain values: what a front end hands the haptic loop (ToolSample) and
// what the loop hands back (ForceSample). Both are trivially copyable, so LatestValueSlot copies
// them as raw words between threads. Vectors are named for their frame (Drake's monogram
// notation, DESIGN §2): p_CT is the tool tip T's position in the camera frame C, f_C a force
// expressed in C.

#include <cstdint>
#include <type_traits>

#include <Eigen/Core>
#include <Eigen/Geometry>

namespace keepout {

/// A 3-vector that can cross threads as raw words (Eigen's vectors are not trivially copyable).
struct Vec3 {
  double x = 0, y = 0, z = 0;

  constexpr Vec3() = default;
  constexpr Vec3(double x_in, double y_in, double z_in) : x(x_in), y(y_in), z(z_in) {}
  // NOLINTNEXTLINE(google-explicit-constructor): a Vec3 is an Eigen vector at rest
  Vec3(const Eigen::Vector3d& v) : x(v.x()), y(v.y()), z(v.z()) {}
  Eigen::Vector3d eigen() const { return {x, y, z}; }
};

/// The haptic loop's verdict on the tool's pose stream (PoseWatchdog decides it once a tick). It
/// travels unchanged through HapticOutput and ForceSample to every front end, which only words
/// it: one value, after ruckig's Result, instead of a flag that each reader classifies again.
enum class PoseFault : std::uint8_t {
  kOk,         ///< trusted: the force may act
  kNoPose,     ///< no pose has arrived yet
  kNonFinite,  ///< the latest pose (tip, jaw axis or master port) is not finite
  kBadStamp,   ///< the latest pose's stamp went backwards, or is not finite
  kStale,      ///< no pose for longer than the watchdog's max_age_s
  kRearming,   ///< fresh again: waiting for the re-arm samples before the force returns
  kStopped,    ///< the loop has stopped (HapticLoop's last sample, a zero force)
  /// The loop follows a moving camera (HapticConfig::track_camera) and the camera's pose is
  /// missing, not finite, or older than max_camera_pose_age_s: the tool cannot be placed on the
  /// anatomy, so the force is 0.
  kCameraStale,
};
/// "ok", "no pose yet", "non-finite pose", "stamp went backwards", "stale", "re-arming",
/// "haptic loop stopped", "camera pose stale".
const char* PoseFaultName(PoseFault fault) noexcept;

/// The tool as the pose stream delivers it.
struct ToolSample {
  double stamp_s = 0;  ///< 0: no pose yet
  Vec3 p_CT;           ///< the tool tip, metres
  /// The master's own position M, rotated into the camera frame and multiplied by the
  /// teleoperation's motion scale (so that it moves as far as the tool does), if the stream has
  /// it: the passivity observer sums the energy at the master's port from its displacements and
  /// compares it with what the wall's spring stores, so the port must be in the tool's units. A
  /// teleoperated tool's pose arrives late and at 100 Hz, and an observer fed with it sees a
  /// delayed wall as a perfect one. Without it, the tool position stands in.
  bool has_master = false;
  Vec3 p_CM;
  /// The jaw axis, a unit vector from the tip towards the wrist (from the PSM's orientation, or
  /// the simulated tool's). Without it the jaws point from the tip at the camera centre.
  bool has_axis = false;
  Vec3 axis_C;
  /// Which master-tool pair this tool is (0: the first; HapticLoop's `arms`): each pair has its
  /// own watchdog, jaws and force against the shared volume.
  std::uint8_t arm = 0;
};

/// The camera's pose in a patient-fixed frame W (the ECM's base), as its stream delivers it:
/// X_WC maps the camera's optical frame C at that instant into W. With a moving camera the tool's
/// pose arrives in C and the safety volume lives in W (PlacedVolume); the loop composes the two.
struct CameraSample {
  double stamp_s = 0;                     ///< 0: no pose yet (the loop's clock)
  Vec3 p_WC;                              ///< the camera's origin in W, metres
  double qw = 1, qx = 0, qy = 0, qz = 0;  ///< R_WC as a unit quaternion

  /// The sample of pose X_WC at stamp t.
  static CameraSample At(double t, const Eigen::Isometry3d& X_WC) {
    CameraSample c;
    c.stamp_s = t;
    c.p_WC = Eigen::Vector3d(X_WC.translation());
    const Eigen::Quaterniond q(X_WC.linear());
    c.qw = q.w();
    c.qx = q.x();
    c.qy = q.y();
    c.qz = q.z();
    return c;
  }
  Eigen::Quaterniond q_WC() const { return {qw, qx, qy, qz}; }
  /// X_WC, its quaternion normalised (the caller checks that it is finite and near unit).
  Eigen::Isometry3d X_WC() const {
    Eigen::Isometry3d X = Eigen::Isometry3d::Identity();
    X.linear() = q_WC().normalized().toRotationMatrix();
    X.translation() = p_WC.eigen();
    return X;
  }
};

/// What the loop applied on one tick.
struct ForceSample {
  double time_s = 0;
  Vec3 f_C;  ///< newtons, camera frame
  double d_m = 0;
  double scale = 0;
  PoseFault fault = PoseFault::kNoPose;
  /// A volume is held and the pose is trusted: a force may act on any tick (HapticOutput).
  bool engaged = false;
  std::uint8_t arm = 0;  ///< the master-tool pair it is for (ToolSample::arm)
  bool faulted() const noexcept { return fault != PoseFault::kOk; }
};

/// Where the haptic loop sends each tick's force (the node's wrench publisher, a test's recorder).
/// Called on the loop thread: an implementation must be real-time safe itself (no allocation, no
/// locks shared with other threads, no I/O, no exceptions).
class ForceSink {
 public:
  virtual ~ForceSink() = default;
  virtual void OnForce(const ForceSample& sample) noexcept = 0;
};

static_assert(std::is_trivially_copyable_v<ToolSample>);
static_assert(std::is_trivially_copyable_v<ForceSample>);
static_assert(std::is_trivially_copyable_v<CameraSample>);

}  // namespace keepout
