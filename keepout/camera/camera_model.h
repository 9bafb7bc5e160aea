#pragma once

#include <array>
#include <cmath>
#include <optional>
#include <string>
#include <vector>

#include <Eigen/Core>

namespace keepout {

/// Lens distortion models, with the names ROS camera_info uses.
enum class DistortionModel {
  kNone,                ///< no coefficients (a rectified camera)
  kPlumbBob,            ///< OpenCV k1 k2 p1 p2 [k3]
  kRationalPolynomial,  ///< OpenCV k1 k2 p1 p2 k3 k4 k5 k6
};

/// "plumb_bob", "rational_polynomial" or "none".
const char* DistortionModelName(DistortionModel model);

/// A pinhole camera with OpenCV's distortion: intrinsics K = [fx s cx; 0 fy cy; 0 0 1], image size,
/// distortion, and the ROS extras R (rectification) and P (projection) kept for round trips.
///
/// Frames and pixels follow DESIGN §2: the optical frame C has x right, y down, z forward; pixel
/// (u, v) has the centre of the top-left pixel at (0, 0). Project() maps a point of the camera's
/// own optical frame to the pixels of its own image (distortion applied). For a cloud in a
/// rectified frame, use the rectified camera (Rectified()).
struct CameraModel {
  /// The largest image side accepted (far above any endoscope; an absurd size in a file would
  /// otherwise size buffers of gigabytes).
  static constexpr int kMaxImageSide = 32768;

  std::string name;
  int width = 0;   ///< image width in pixels
  int height = 0;  ///< image height in pixels
  double fx = 0, fy = 0, cx = 0, cy = 0, skew = 0;
  DistortionModel distortion_model = DistortionModel::kNone;
  /// As given in the file: empty, 4 or 5 (plumb_bob), or 8 (rational_polynomial) values.
  std::vector<double> distortion;
  Eigen::Matrix3d rectification = Eigen::Matrix3d::Identity();  ///< ROS R
  /// ROS P. Unset (NaN) means "derive [K | 0]" when written.
  Eigen::Matrix<double, 3, 4> projection = Eigen::Matrix<double, 3, 4>::Constant(NAN);

  /// A camera without distortion.
  static CameraModel Pinhole(int width, int height, double fx, double fy, double cx, double cy,
                             double skew = 0.0);

  Eigen::Matrix3d K() const;
  /// P if it was given, otherwise [K | 0].
  Eigen::Matrix<double, 3, 4> ProjectionOrDefault() const;
  /// True if any distortion coefficient is non-zero.
  bool HasDistortion() const;
  /// The camera of the rectified image: K = P's left 3x3, no distortion, R = identity.
  CameraModel Rectified() const;

  /// Checks the invariants the rest of keepout relies on.
  /// @throws InputError naming the field (for example "camera_matrix: fx = -3 must be > 0").
  void Validate() const;

  /// Distorts normalised image coordinates (x/z, y/z).
  Eigen::Vector2d Distort(const Eigen::Vector2d& undistorted) const;
  /// Inverts Distort() by Newton's method; nullopt where it does not converge (far outside the
  /// calibrated field of view, where strong radial terms fold the image over).
  std::optional<Eigen::Vector2d> Undistort(const Eigen::Vector2d& distorted) const;

  /// Pixel of p_C. The result is NaN when p_C.z() <= 0 or p_C is not finite.
  Eigen::Vector2d Project(const Eigen::Vector3d& p_C) const;
  /// The ray through a pixel, scaled to z = 1; nullopt where Undistort() fails.
  std::optional<Eigen::Vector3d> Unproject(const Eigen::Vector2d& pixel) const;

  /// True if the pixel lies on the image: u in [-0.5, width - 0.5), v in [-0.5, height - 0.5).
  bool InImage(const Eigen::Vector2d& pixel) const {
    return pixel.x() >= -0.5 && pixel.x() < width - 0.5 && pixel.y() >= -0.5 &&
           pixel.y() < height - 0.5;
  }
};

/// The projection without distortion, written for hot loops. It is exactly what
/// CameraModel::Project computes when the camera has no distortion (same operations, same order),
/// so a fast path and a reference path that both call it see bit-identical pixels.
struct PinholeProjector {
  double fx, fy, cx, cy, skew;
  explicit PinholeProjector(const CameraModel& camera)
      : fx(camera.fx), fy(camera.fy), cx(camera.cx), cy(camera.cy), skew(camera.skew) {}
  /// Requires z > 0.
  void operator()(double x, double y, double z, double* u, double* v) const {
    const double inv_z = 1.0 / z;
    const double xn = x * inv_z;
    const double yn = y * inv_z;
    *u = fx * xn + skew * yn + cx;
    *v = fy * yn + cy;
  }
};

}  // namespace keepout
