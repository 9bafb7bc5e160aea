#include "keepout/render/selection_view.h"

#include <algorithm>
#include <cmath>

#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include "keepout/common/atomic_file.h"
#include "keepout/common/error.h"

namespace keepout {

cv::Mat RenderSelectionView(const PointCloud& cloud, const CameraModel& camera, const Lasso& lasso,
                            const std::vector<std::uint32_t>& selected) {
  cv::Mat image(camera.height, camera.width, CV_8UC3, cv::Scalar(60, 20, 10));
  const bool pixel_grid = cloud.organized() &&
                          cloud.width == static_cast<std::size_t>(camera.width) &&
                          cloud.height == static_cast<std::size_t>(camera.height);
  std::vector<bool> is_selected(cloud.size(), false);
  for (std::uint32_t i : selected) is_selected.at(i) = true;

  // Depth range from the 2nd to the 98th percentile of valid points, so outliers do not wash it
  // out.
  std::vector<float> depths;
  for (const auto& p : cloud.points) {
    if (IsValidCameraPoint(p)) depths.push_back(p.z());
  }
  if (depths.empty()) return image;
  std::sort(depths.begin(), depths.end());
  const float near_z = depths[depths.size() * 2 / 100], far_z = depths[depths.size() * 98 / 100];
  const float span = std::max(far_z - near_z, 1e-6f);

  for (std::size_t i = 0; i < cloud.size(); ++i) {
    const Eigen::Vector3f& p = cloud.points[i];
    if (!IsValidCameraPoint(p)) continue;
    int u, v;
    if (pixel_grid) {
      u = static_cast<int>(i % cloud.width);
      v = static_cast<int>(i / cloud.width);
    } else {
      const Eigen::Vector2d pixel = camera.Project(p.cast<double>());
      if (!camera.InImage(pixel)) continue;
      u = static_cast<int>(std::lround(pixel.x()));
      v = static_cast<int>(std::lround(pixel.y()));
      if (u < 0 || v < 0 || u >= camera.width || v >= camera.height) continue;
    }
    const float t = std::clamp((p.z() - near_z) / span, 0.0f, 1.0f);
    const double grey = 40 + 200 * (1.0 - t);
    cv::Vec3b& pixel = image.at<cv::Vec3b>(v, u);
    if (is_selected[i]) {
      pixel = cv::Vec3b(cv::saturate_cast<uchar>(0.45 * grey),
                        cv::saturate_cast<uchar>(0.55 * grey + 110),
                        cv::saturate_cast<uchar>(0.45 * grey));
    } else {
      pixel = cv::Vec3b(cv::saturate_cast<uchar>(grey), cv::saturate_cast<uchar>(grey),
                        cv::saturate_cast<uchar>(grey));
    }
  }

  // The lasso, with sub-pixel vertices (4 fractional bits).
  std::vector<cv::Point> outline;
  for (const Eigen::Vector2d& vertex : lasso.vertices()) {
    outline.emplace_back(static_cast<int>(std::lround(vertex.x() * 16)),
                         static_cast<int>(std::lround(vertex.y() * 16)));
  }
  cv::polylines(image, outline, true, cv::Scalar(0, 230, 255), 2, cv::LINE_AA, 4);
  const std::string label = std::to_string(selected.size()) + " points selected";
  cv::putText(image, label, {12, 28}, cv::FONT_HERSHEY_SIMPLEX, 0.7, cv::Scalar(0, 0, 0), 4,
              cv::LINE_AA);
  cv::putText(image, label, {12, 28}, cv::FONT_HERSHEY_SIMPLEX, 0.7, cv::Scalar(255, 255, 255), 1,
              cv::LINE_AA);
  return image;
}

void WritePng(const std::filesystem::path& path, const cv::Mat& image) {
  std::vector<uchar> bytes;
  if (!cv::imencode(".png", image, bytes))
    throw InputError(path.string() + ": PNG encoding failed");
  WriteFileAtomically(path,
                      std::string_view(reinterpret_cast<const char*>(bytes.data()), bytes.size()));
}

}  // namespace keepout
