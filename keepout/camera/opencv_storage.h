#pragma once

// OpenCV FileStorage helpers shared by the camera and stereo-rig readers (not a public API).

#include <string>
#include <vector>

#include <opencv2/core.hpp>

#include "keepout/common/error.h"

namespace keepout::internal {

/// The first of `names` present, as CV_64F; empty if absent and not required.
/// @throws InputError naming the field.
cv::Mat OpenCvMatrix(const cv::FileStorage& fs, const std::vector<std::string>& names,
                     bool required, std::string* found_name);

/// An integer field. @throws InputError if missing or not an integer.
int OpenCvInt(const cv::FileStorage& fs, const std::string& field);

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
