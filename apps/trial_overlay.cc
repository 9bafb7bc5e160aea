#include "apps/trial_overlay.h"

#include <optional>

#include "keepout/render/ar_overlay.h"

namespace keepout::apps {

namespace {

// The organised cloud's point at a pixel, or failing that the first with depth in the growing
// squares around it, up to 7 x 7 (an outline vertex can fall where there is no depth).
std::optional<Eigen::Vector3d> PointNear(const PointCloud& cloud, const Eigen::Vector2d& pixel) {
  const long col = std::lround(pixel.x()), row = std::lround(pixel.y());
  for (long r = 0; r < 4; ++r) {
    for (long y = row - r; y <= row + r; ++y) {
      for (long x = col - r; x <= col + r; ++x) {
        if (x < 0 || y < 0 || x >= static_cast<long>(cloud.width) ||
            y >= static_cast<long>(cloud.height)) {
          continue;
        }
        const Eigen::Vector3f& p =
            cloud.points[static_cast<std::size_t>(y) * cloud.width + static_cast<std::size_t>(x)];
        if (p.allFinite()) return p.cast<double>();
      }
    }
  }
  return std::nullopt;
}

}  // namespace

cv::Mat RenderTrialOverlay(const NephrectomyTask& task, const TrialRecording& recording,
                           bool right) {
  ArOverlay overlay;
  const PointCloud& cloud = task.area_cloud();
  if (recording.lasso) {
    for (const std::uint32_t i : recording.selected) {
      if (cloud.points[i].allFinite()) overlay.region_C.push_back(cloud.points[i].cast<double>());
    }
    // The outline on the tissue: each vertex at the nearest pixel with depth.
    std::vector<Eigen::Vector3d>& outline = overlay.outlines_C.emplace_back();
    for (const Eigen::Vector2d& v : recording.lasso->vertices()) {
      if (const auto p = PointNear(cloud, v)) outline.push_back(*p);
    }
  }
  const std::size_t cut = std::min(recording.snapshot_cut_points, recording.cut_C.size());
  overlay.cut_C.assign(recording.cut_C.begin(), recording.cut_C.begin() + static_cast<long>(cut));
  for (const std::size_t b : recording.cut_breaks) {
    if (b < cut) overlay.cut_breaks.push_back(b);
  }
  overlay.has_tool = true;
  overlay.tool_C = recording.snapshot.tool_rest;  // on the left image: the tissue at rest
  overlay.tool_in_contact = recording.snapshot.cutting;
  overlay.proximity_m = recording.snapshot.volume_distance_m;
  if (!right) return RenderArOverlay(task.left().colour, task.rig().left, overlay);
  return RenderArOverlay(task.right().colour, task.rig().right, overlay, task.rig().R,
                         task.rig().T);
}

}  // namespace keepout::apps
