#pragma once

#include <cstdint>
#include <filesystem>
#include <vector>

#include <opencv2/core.hpp>

#include "keepout/camera/camera_model.h"
#include "keepout/cloud/point_cloud.h"
#include "keepout/selection/lasso.h"

namespace keepout {

/// A picture of a selection, for the researcher at the console: the cloud's depth as shading
/// (near is bright; pixels without depth are dark blue), the selected points tinted green, and
/// the lasso outline in yellow. An organised cloud of the camera's size is drawn pixel for pixel;
/// any other cloud is projected with the camera. BGR, the camera's size.
cv::Mat RenderSelectionView(const PointCloud& cloud, const CameraModel& camera, const Lasso& lasso,
                            const std::vector<std::uint32_t>& selected);

/// Encodes as PNG and writes atomically.
/// @throws InputError if encoding or writing fails.
void WritePng(const std::filesystem::path& path, const cv::Mat& image);

}  // namespace keepout
