#include "keepout/camera/camera_model.h"

#include <sstream>

#include <Eigen/Dense>

#include "keepout/common/error.h"

namespace keepout {

const char* DistortionModelName(DistortionModel model) {
  switch (model) {
    case DistortionModel::kNone:
      return "none";
    case DistortionModel::kPlumbBob:
      return "plumb_bob";
    case DistortionModel::kRationalPolynomial:
      return "rational_polynomial";
  }
  return "?";
}

CameraModel CameraModel::Pinhole(int width, int height, double fx, double fy, double cx, double cy,
                                 double skew) {
  CameraModel camera;
  camera.width = width;
  camera.height = height;
  camera.fx = fx;
  camera.fy = fy;
  camera.cx = cx;
  camera.cy = cy;
  camera.skew = skew;
  camera.Validate();
  return camera;
}

Eigen::Matrix3d CameraModel::K() const {
  Eigen::Matrix3d k;
  k << fx, skew, cx, 0, fy, cy, 0, 0, 1;
  return k;
}

Eigen::Matrix<double, 3, 4> CameraModel::ProjectionOrDefault() const {
  if (projection.allFinite()) return projection;
  Eigen::Matrix<double, 3, 4> p = Eigen::Matrix<double, 3, 4>::Zero();
  p.leftCols<3>() = K();
  return p;
}

bool CameraModel::HasDistortion() const {
  for (double d : distortion) {
    if (d != 0.0) return true;
  }
  return false;
}

CameraModel CameraModel::Rectified() const {
  const Eigen::Matrix<double, 3, 4> p = ProjectionOrDefault();
  CameraModel rectified = *this;
  rectified.fx = p(0, 0);
  rectified.skew = p(0, 1);
  rectified.cx = p(0, 2);
  rectified.fy = p(1, 1);
  rectified.cy = p(1, 2);
  rectified.distortion_model = DistortionModel::kNone;
  rectified.distortion.clear();
  rectified.rectification.setIdentity();
  rectified.projection = p;
  return rectified;
}

namespace {

template <typename T>
std::string Str(const T& value) {
  std::ostringstream s;
  s.precision(10);
  s << value;
  return s.str();
}

}  // namespace

void CameraModel::Validate() const {
  if (width <= 0 || height <= 0) {
    throw InputError("image_width/image_height: the image size " + Str(width) + "x" + Str(height) +
                     " must be positive");
  }
  if (width > kMaxImageSide || height > kMaxImageSide) {
    throw InputError("image_width/image_height: the image size " + Str(width) + "x" + Str(height) +
                     " is larger than " + Str(kMaxImageSide) + " on a side (a typo?)");
  }
  for (double value : {fx, fy, cx, cy, skew}) {
    if (!std::isfinite(value)) throw InputError("camera_matrix: contains a non-finite value");
  }
  if (!(fx > 0) || !(fy > 0)) {
    throw InputError("camera_matrix: focal lengths fx = " + Str(fx) + ", fy = " + Str(fy) +
                     " must be > 0");
  }
  if (cx < 0 || cx > width || cy < 0 || cy > height) {
    throw InputError("camera_matrix: principal point (" + Str(cx) + ", " + Str(cy) +
                     ") lies outside the " + Str(width) + "x" + Str(height) +
                     " image; are image_width/image_height those of this calibration?");
  }
  const std::size_t n = distortion.size();
  switch (distortion_model) {
    case DistortionModel::kNone:
      if (HasDistortion()) {
        throw InputError("distortion_coefficients: non-zero coefficients need a distortion_model");
      }
      break;
    case DistortionModel::kPlumbBob:
      if (n != 4 && n != 5) {
        throw InputError(
            "distortion_coefficients: plumb_bob takes 4 or 5 values (k1 k2 p1 p2 k3), "
            "got " +
            Str(n));
      }
      break;
    case DistortionModel::kRationalPolynomial:
      if (n != 8) {
        throw InputError(
            "distortion_coefficients: rational_polynomial takes 8 values "
            "(k1 k2 p1 p2 k3 k4 k5 k6), got " +
            Str(n));
      }
      break;
  }
  for (double d : distortion) {
    if (!std::isfinite(d)) throw InputError("distortion_coefficients: contains a non-finite value");
  }
  if (!rectification.allFinite()) throw InputError("rectification_matrix: non-finite value");
  const double orthogonality =
      (rectification * rectification.transpose() - Eigen::Matrix3d::Identity())
          .cwiseAbs()
          .maxCoeff();
  if (orthogonality > 1e-5 || rectification.determinant() < 0) {
    throw InputError("rectification_matrix: not a rotation (|R R^T - I| = " + Str(orthogonality) +
                     ", det = " + Str(rectification.determinant()) + ")");
  }
  const bool projection_unset = projection.array().isNaN().all();
  if (!projection_unset) {
    if (!projection.allFinite()) throw InputError("projection_matrix: contains a non-finite value");
    if (projection(2, 0) != 0 || projection(2, 1) != 0 || projection(2, 2) != 1 ||
        projection(1, 0) != 0 || projection(2, 3) != 0) {
      throw InputError(
          "projection_matrix: expected the form [fx' s cx' Tx; 0 fy' cy' Ty; 0 0 1 0]");
    }
    if (!(projection(0, 0) > 0) || !(projection(1, 1) > 0)) {
      throw InputError("projection_matrix: focal lengths must be > 0");
    }
  }
}

Eigen::Vector2d CameraModel::Distort(const Eigen::Vector2d& undistorted) const {
  if (distortion.empty()) return undistorted;
  auto coefficient = [this](std::size_t i) { return i < distortion.size() ? distortion[i] : 0.0; };
  const double k1 = coefficient(0), k2 = coefficient(1), p1 = coefficient(2), p2 = coefficient(3),
               k3 = coefficient(4), k4 = coefficient(5), k5 = coefficient(6), k6 = coefficient(7);
  const double x = undistorted.x(), y = undistorted.y();
  const double r2 = x * x + y * y;
  const double r4 = r2 * r2, r6 = r4 * r2;
  const double radial = (1 + k1 * r2 + k2 * r4 + k3 * r6) / (1 + k4 * r2 + k5 * r4 + k6 * r6);
  return {x * radial + 2 * p1 * x * y + p2 * (r2 + 2 * x * x),
          y * radial + p1 * (r2 + 2 * y * y) + 2 * p2 * x * y};
}

std::optional<Eigen::Vector2d> CameraModel::Undistort(const Eigen::Vector2d& distorted) const {
  if (!distorted.allFinite()) return std::nullopt;
  if (!HasDistortion()) return distorted;
  Eigen::Vector2d x = distorted;
  constexpr double kStep = 1e-7;
  for (int iteration = 0; iteration < 50; ++iteration) {
    const Eigen::Vector2d residual = Distort(x) - distorted;
    if (!residual.allFinite()) return std::nullopt;
    if (residual.norm() < 1e-14) return x;
    Eigen::Matrix2d jacobian;
    for (int axis = 0; axis < 2; ++axis) {
      Eigen::Vector2d step = Eigen::Vector2d::Zero();
      step[axis] = kStep;
      jacobian.col(axis) = (Distort(x + step) - Distort(x - step)) / (2 * kStep);
    }
    const double det = jacobian.determinant();
    if (!std::isfinite(det) || std::abs(det) < 1e-12) return std::nullopt;
    x -= jacobian.inverse() * residual;
  }
  return (Distort(x) - distorted).norm() < 1e-10 ? std::optional<Eigen::Vector2d>(x) : std::nullopt;
}

Eigen::Vector2d CameraModel::Project(const Eigen::Vector3d& p_C) const {
  if (!p_C.allFinite() || !(p_C.z() > 0)) return Eigen::Vector2d::Constant(NAN);
  Eigen::Vector2d pixel;
  if (!HasDistortion()) {
    PinholeProjector (*this)(p_C.x(), p_C.y(), p_C.z(), &pixel.x(), &pixel.y());
    return pixel;
  }
  const double inv_z = 1.0 / p_C.z();
  const Eigen::Vector2d d = Distort({p_C.x() * inv_z, p_C.y() * inv_z});
  return {fx * d.x() + skew * d.y() + cx, fy * d.y() + cy};
}

std::optional<Eigen::Vector3d> CameraModel::Unproject(const Eigen::Vector2d& pixel) const {
  const double yd = (pixel.y() - cy) / fy;
  const double xd = (pixel.x() - cx - skew * yd) / fx;
  const std::optional<Eigen::Vector2d> normalised = Undistort({xd, yd});
  if (!normalised) return std::nullopt;
  return Eigen::Vector3d(normalised->x(), normalised->y(), 1.0);
}

}  // namespace keepout
