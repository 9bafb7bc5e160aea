#pragma once

// The OpenCV FileStorage YAML flavour, shared by the camera and stereo-rig readers (not a public
// API). Reading goes through yaml-cpp, not cv::FileStorage: OpenCV 4.6's own parser can loop for
// ever on a few malformed bytes, and it sizes a matrix from its header before it has read the data.
// Writing still uses cv::FileStorage, whose output this reader accepts.

#include <string>
#include <vector>

#include <opencv2/core.hpp>
#include <yaml-cpp/yaml.h>

#include "keepout/common/error.h"

namespace keepout::internal {

/// The largest matrix the calibration readers take (rows x cols): a camera matrix is 3x3, a
/// projection 3x4, a distortion row 14 at most.
inline constexpr int kMaxOpenCvMatrixValues = 1024;

/// A parsed OpenCV YAML document (`%YAML:1.0`, `!!opencv-matrix` maps of rows, cols, dt, data).
class OpenCvYaml {
 public:
  /// @throws InputError "OpenCV YAML syntax error: line L, column C: ..." or, for a document that
  /// is not a map, "not an OpenCV FileStorage YAML map".
  explicit OpenCvYaml(const std::string& text);

  /// The first of `names` present, as a CV_64F matrix; empty if absent and not required.
  /// @throws InputError naming the field and what is wrong with it (sizes, dt, data count).
  cv::Mat Matrix(const std::vector<std::string>& names, bool required, std::string* found_name) const;

  /// An integer field. @throws InputError if missing or not an integer in int's range.
  int Int(const std::string& field) const;

  /// A string field; empty if absent. @throws InputError if it is a list or a map.
  std::string String(const std::string& field) const;

 private:
  YAML::Node root_;
};

/// An Eigen matrix as a CV_64F cv::Mat.
template <typename Matrix>
cv::Mat ToCv(const Matrix& m) {
  cv::Mat out(static_cast<int>(m.rows()), static_cast<int>(m.cols()), CV_64F);
  for (int r = 0; r < out.rows; ++r) {
    for (int c = 0; c < out.cols; ++c) out.at<double>(r, c) = m(r, c);
  }
  return out;
}

/// A camera's distortion coefficients as one CV_64F row; empty when it has none.
inline cv::Mat DistortionRow(const std::vector<double>& coefficients) {
  return coefficients.empty() ? cv::Mat() : cv::Mat(coefficients, true).reshape(1, 1);
}

}  // namespace keepout::internal
