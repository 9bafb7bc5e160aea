#include "keepout/camera/stereo_rig.h"

#include <cmath>
#include <fstream>
#include <sstream>
#include <vector>

#include <Eigen/LU>
#include <Eigen/SVD>
#include <opencv2/core.hpp>

#include "keepout/camera/camera_yaml.h"
#include "keepout/camera/opencv_storage.h"
#include "keepout/common/atomic_file.h"
#include "keepout/common/error.h"

namespace keepout {
namespace {

// A calibration's R is a rotation up to its file's rounding: snap it to the nearest one, and
// reject what is not close.
Eigen::Matrix3d NearestRotation(const Eigen::Matrix3d& m, const std::string& field) {
  if (!m.allFinite()) throw InputError(field + ": not finite");
  const Eigen::JacobiSVD<Eigen::Matrix3d> svd(m, Eigen::ComputeFullU | Eigen::ComputeFullV);
  Eigen::Matrix3d r = svd.matrixU() * svd.matrixV().transpose();
  if (r.determinant() < 0 || (m - r).norm() > 1e-3) {
    throw InputError(field + ": not a rotation (its rows must be orthonormal, determinant +1)");
  }
  return r;
}

Eigen::MatrixXd FromCv(const cv::Mat& m) {
  Eigen::MatrixXd out(m.rows, m.cols);
  for (int r = 0; r < m.rows; ++r) {
    for (int c = 0; c < m.cols; ++c) out(r, c) = m.at<double>(r, c);
  }
  return out;
}

CameraModel CameraFrom(const cv::Mat& k, const cv::Mat& d, int width, int height,
                       const std::string& k_name, const std::string& d_name) {
  if (k.rows != 3 || k.cols != 3) throw InputError(k_name + ": expected 3x3");
  if (std::abs(k.at<double>(1, 0)) > 0 || std::abs(k.at<double>(2, 0)) > 0 ||
      std::abs(k.at<double>(2, 1)) > 0 || k.at<double>(2, 2) != 1.0) {
    throw InputError(k_name + ": expected [fx s cx; 0 fy cy; 0 0 1]");
  }
  CameraModel camera =
      CameraModel::Pinhole(width, height, k.at<double>(0, 0), k.at<double>(1, 1),
                           k.at<double>(0, 2), k.at<double>(1, 2), k.at<double>(0, 1));
  if (!d.empty()) {
    if (d.rows != 1 && d.cols != 1) throw InputError(d_name + ": expected one row or column");
    camera.distortion.assign(d.begin<double>(), d.end<double>());
    const std::size_t n = camera.distortion.size();
    if (n == 4 || n == 5) {
      camera.distortion_model = DistortionModel::kPlumbBob;
    } else if (n == 8) {
      camera.distortion_model = DistortionModel::kRationalPolynomial;
    } else {
      throw InputError(d_name + ": expected 4, 5 or 8 coefficients, got " + std::to_string(n));
    }
  }
  try {
    camera.Validate();
  } catch (const InputError& e) {
    throw InputError(k_name + "/" + d_name + ": " + e.what());
  }
  return camera;
}

std::string ReadText(const std::filesystem::path& path, const char* what) {
  std::ifstream in(path, std::ios::binary);
  if (!in) throw InputError(path.string() + ": cannot open " + what);
  std::stringstream text;
  text << in.rdbuf();
  return text.str();
}

// Whitespace-separated numbers, exactly `count` of them.
std::vector<double> ReadNumbers(const std::filesystem::path& path, std::size_t count) {
  std::istringstream in(ReadText(path, "calibration file"));
  std::vector<double> values;
  std::string token;
  while (in >> token) {
    char* end = nullptr;
    const double v = std::strtod(token.c_str(), &end);
    if (*end != '\0' || !std::isfinite(v)) {
      throw InputError(path.string() + ": '" + token + "' is not a number");
    }
    values.push_back(v);
  }
  if (values.size() != count) {
    throw InputError(path.string() + ": expected " + std::to_string(count) + " numbers, found " +
                     std::to_string(values.size()));
  }
  return values;
}

}  // namespace

StereoRig StereoRig::Rectified(const CameraModel& left_rectified, double baseline_m) {
  StereoRig rig;
  rig.left = left_rectified;
  rig.right = left_rectified;
  rig.T = Eigen::Vector3d(-baseline_m, 0, 0);
  return rig;
}

void StereoRig::Validate() const {
  try {
    left.Validate();
  } catch (const InputError& e) {
    throw InputError(std::string("left camera: ") + e.what());
  }
  try {
    right.Validate();
  } catch (const InputError& e) {
    throw InputError(std::string("right camera: ") + e.what());
  }
  if (left.width != right.width || left.height != right.height) {
    throw InputError("the cameras differ in size: " + std::to_string(left.width) + "x" +
                     std::to_string(left.height) + " and " + std::to_string(right.width) + "x" +
                     std::to_string(right.height));
  }
  if (!R.allFinite() || (R.transpose() * R - Eigen::Matrix3d::Identity()).norm() > 1e-6 ||
      R.determinant() < 0) {
    throw InputError("R: not a rotation");
  }
  const double b = T.norm();
  if (!T.allFinite() || !(b > 0)) throw InputError("T: the baseline must be finite and non-zero");
  if (b >= 1.0) {
    throw InputError("T: a baseline of " + std::to_string(b) +
                     " m; T is in metres (an endoscope's is 0.004 to 0.006)");
  }
}

StereoRig ParseStereoRig(const std::string& text, const std::string& source) {
  try {
    const internal::OpenCvYaml fs(text);
    const int width = fs.Int("image_width");
    const int height = fs.Int("image_height");
    std::string k1n, d1n, k2n, d2n, rn, tn;
    const cv::Mat k1 = fs.Matrix({"K1", "M1"}, true, &k1n);
    const cv::Mat d1 = fs.Matrix({"D1"}, true, &d1n);
    const cv::Mat k2 = fs.Matrix({"K2", "M2"}, true, &k2n);
    const cv::Mat d2 = fs.Matrix({"D2"}, true, &d2n);
    const cv::Mat r = fs.Matrix({"R"}, true, &rn);
    const cv::Mat t = fs.Matrix({"T"}, true, &tn);
    StereoRig rig;
    rig.left = CameraFrom(k1, d1, width, height, k1n, d1n);
    rig.right = CameraFrom(k2, d2, width, height, k2n, d2n);
    if (r.rows != 3 || r.cols != 3) throw InputError("R: expected 3x3");
    rig.R = NearestRotation(FromCv(r), "R");
    if (t.total() != 3) throw InputError("T: expected 3 values");
    rig.T = Eigen::Vector3d(t.at<double>(0), t.at<double>(1), t.at<double>(2));
    rig.Validate();
    return rig;
  } catch (const InputError& e) {
    throw InputError(source + ": " + e.what());
  }
}

StereoRig ReadStereoRig(const std::filesystem::path& path) {
  return ParseStereoRig(ReadText(path, "stereo calibration"), path.string());
}

std::string FormatStereoRig(const StereoRig& rig) {
  rig.Validate();
  cv::FileStorage fs(".yml", cv::FileStorage::WRITE | cv::FileStorage::MEMORY);
  fs << "image_width" << rig.left.width << "image_height" << rig.left.height;
  auto distortion = [](const CameraModel& camera) {
    cv::Mat d = cv::Mat::zeros(1, 5, CV_64F);
    if (!camera.distortion.empty()) {
      d = cv::Mat(1, static_cast<int>(camera.distortion.size()), CV_64F);
      for (std::size_t i = 0; i < camera.distortion.size(); ++i)
        d.at<double>(0, static_cast<int>(i)) = camera.distortion[i];
    }
    return d;
  };
  fs << "K1" << internal::ToCv(rig.left.K()) << "D1" << distortion(rig.left);
  fs << "K2" << internal::ToCv(rig.right.K()) << "D2" << distortion(rig.right);
  fs << "R" << internal::ToCv(rig.R) << "T" << internal::ToCv(rig.T);
  return fs.releaseAndGetString();
}

void WriteStereoRig(const std::filesystem::path& path, const StereoRig& rig) {
  WriteFileAtomically(path, FormatStereoRig(rig));
}

StereoRig ReadRosStereoPair(const std::filesystem::path& left_path,
                            const std::filesystem::path& right_path) {
  const CameraModel left = ReadCameraYaml(left_path), right = ReadCameraYaml(right_path);
  const Eigen::Matrix<double, 3, 4> pl = left.projection, pr = right.projection;
  if (!pl.allFinite() || !pr.allFinite()) {
    throw InputError(right_path.string() +
                     ": a rectified pair needs projection_matrix in both files");
  }
  if (std::abs(pl(0, 0) - pr(0, 0)) > 1e-9 * pl(0, 0) ||
      std::abs(pl(1, 1) - pr(1, 1)) > 1e-9 * pl(1, 1) || std::abs(pl(1, 2) - pr(1, 2)) > 1e-6) {
    throw InputError(right_path.string() +
                     ": projection_matrix differs from the left one in fx, fy or cy; the pair "
                     "is not rectified");
  }
  const double baseline = -pr(0, 3) / pr(0, 0);
  if (!(baseline > 0)) {
    throw InputError(right_path.string() +
                     ": projection_matrix P[0][3] = " + std::to_string(pr(0, 3)) +
                     " must be -fx * baseline (< 0) for the right camera");
  }
  StereoRig rig;
  rig.left = left.Rectified();
  rig.right = right.Rectified();
  rig.T = Eigen::Vector3d(-baseline, 0, 0);
  rig.Validate();
  return rig;
}

StereoRig ReadHamlynCalibration(const std::filesystem::path& folder, int width, int height) {
  auto matrix = [&](const char* name) {
    const std::vector<double> v = ReadNumbers(folder / name, 9);
    cv::Mat k(3, 3, CV_64F);
    for (int i = 0; i < 9; ++i) k.at<double>(i / 3, i % 3) = v[static_cast<std::size_t>(i)];
    return k;
  };
  auto distortion = [&](const char* name) {
    const std::vector<double> v = ReadNumbers(folder / name, 5);
    cv::Mat d(1, 5, CV_64F);
    for (int i = 0; i < 5; ++i) d.at<double>(0, i) = v[static_cast<std::size_t>(i)];
    return d;
  };
  StereoRig rig;
  rig.left = CameraFrom(matrix("calib.left.intrinsic.txt"), distortion("calib.left.distortion.txt"),
                        width, height, "calib.left.intrinsic.txt", "calib.left.distortion.txt");
  rig.right =
      CameraFrom(matrix("calib.right.intrinsic.txt"), distortion("calib.right.distortion.txt"),
                 width, height, "calib.right.intrinsic.txt", "calib.right.distortion.txt");
  const std::filesystem::path l2r = folder / "calib.l2r.4x4";
  const std::vector<double> m = ReadNumbers(l2r, 16);
  Eigen::Matrix3d r;
  for (std::size_t row = 0; row < 3; ++row) {
    for (std::size_t col = 0; col < 3; ++col)
      r(static_cast<Eigen::Index>(row), static_cast<Eigen::Index>(col)) = m[row * 4 + col];
  }
  if (m[12] != 0 || m[13] != 0 || m[14] != 0 || m[15] != 1) {
    throw InputError(l2r.string() + ": the last row must be 0 0 0 1");
  }
  rig.R = NearestRotation(r, l2r.string());
  rig.T = Eigen::Vector3d(m[3], m[7], m[11]) * 1e-3;  // millimetres
  try {
    rig.Validate();
  } catch (const InputError& e) {
    throw InputError(folder.string() + ": " + e.what());
  }
  return rig;
}

}  // namespace keepout
