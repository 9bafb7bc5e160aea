#include "keepout/render/ar_overlay.h"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <optional>

#include <opencv2/imgproc.hpp>

#include "keepout/common/error.h"

namespace keepout {
namespace {

std::optional<cv::Point> ToPixel(const CameraModel& eye, const Eigen::Matrix3d& R,
                                 const Eigen::Vector3d& T, const Eigen::Vector3d& p_C) {
  const Eigen::Vector2d px = eye.Project(R * p_C + T);
  if (!px.allFinite() || std::abs(px.x()) > 1e5 || std::abs(px.y()) > 1e5) return std::nullopt;
  return cv::Point(static_cast<int>(std::lround(px.x())), static_cast<int>(std::lround(px.y())));
}

}  // namespace

cv::Vec3b ProximityColour(double t) {
  t = std::clamp(std::isfinite(t) ? t : 1.0, 0.0, 1.0);
  // Red -> yellow over the first half, yellow -> green over the second.
  const double red = t < 0.5 ? 255 : 255 * (1 - t) * 2;
  const double green = t < 0.5 ? 255 * t * 2 : 255 - 55 * (t - 0.5) * 2;
  return {0, static_cast<std::uint8_t>(green), static_cast<std::uint8_t>(red)};
}

const cv::Scalar kWarningBgr(0, 140, 255);  // orange

cv::Mat RenderArOverlay(const cv::Mat& eye_bgr, const CameraModel& eye, const ArOverlay& overlay,
                        const Eigen::Matrix3d& R, const Eigen::Vector3d& T) {
  if (eye_bgr.type() != CV_8UC3 || eye_bgr.cols != eye.width || eye_bgr.rows != eye.height) {
    throw InputError("the overlay needs an 8-bit BGR image of the camera's size");
  }
  cv::Mat out = eye_bgr.clone();
  // The safety area, tinted by each point's distance to the tool (blended over the tissue).
  if (!overlay.region_C.empty()) {
    cv::Mat tint = out.clone();
    for (const Eigen::Vector3d& p : overlay.region_C) {
      const auto px = ToPixel(eye, R, T, p);
      if (!px) continue;
      double d = overlay.has_tool ? (p - overlay.tool_C).norm() : overlay.full_scale_m;
      for (const Eigen::Vector3d& tool : overlay.more_tools_C) d = std::min(d, (p - tool).norm());
      const cv::Vec3b colour = ProximityColour(d / overlay.full_scale_m);
      for (int dy = 0; dy < 2; ++dy) {  // 2x2 splats leave no holes in the other eye
        for (int dx = 0; dx < 2; ++dx) {
          const int x = px->x + dx, y = px->y + dy;
          if (x >= 0 && y >= 0 && x < out.cols && y < out.rows) tint.at<cv::Vec3b>(y, x) = colour;
        }
      }
    }
    cv::addWeighted(tint, 0.55, out, 0.45, 0, out);
  }
  auto polyline = [&](const std::vector<Eigen::Vector3d>& points, std::size_t begin,
                      std::size_t end, bool closed, const cv::Scalar& colour, int thickness) {
    std::vector<cv::Point> pixels;
    for (std::size_t i = begin; i < end; ++i) {
      if (const auto px = ToPixel(eye, R, T, points[i])) pixels.push_back(*px);
    }
    if (pixels.size() >= 2) {
      cv::polylines(out, std::vector<std::vector<cv::Point>>{pixels}, closed, colour, thickness,
                    cv::LINE_AA);
    }
  };
  for (const std::vector<Eigen::Vector3d>& outline : overlay.outlines_C)
    polyline(outline, 0, outline.size(), true, cv::Scalar(0, 230, 255), 1);
  if (!overlay.stroke_C.empty()) {
    polyline(overlay.stroke_C, 0, overlay.stroke_C.size(), false, cv::Scalar(0, 230, 255), 2);
  }
  if (overlay.has_pointer) {
    if (const auto px = ToPixel(eye, R, T, overlay.pointer_C)) {
      cv::drawMarker(out, *px, cv::Scalar(0, 0, 0), cv::MARKER_CROSS, 17, 4, cv::LINE_AA);
      cv::drawMarker(out, *px, cv::Scalar(0, 230, 255), cv::MARKER_CROSS, 15, 2, cv::LINE_AA);
    }
  }
  // The cut, stroke by stroke.
  std::size_t start = 0;
  std::vector<std::size_t> breaks = overlay.cut_breaks;
  breaks.push_back(overlay.cut_C.size());
  for (const std::size_t b : breaks) {
    const std::size_t stop = std::min(b, overlay.cut_C.size());
    if (stop > start) polyline(overlay.cut_C, start, stop, false, cv::Scalar(255, 90, 20), 2);
    start = stop;
  }
  auto draw_tool = [&](const Eigen::Vector3d& tool_C, bool in_contact) {
    const auto tip = ToPixel(eye, R, T, tool_C);
    const auto top = ToPixel(eye, R, T, tool_C + 0.03 * overlay.shaft_direction_C.normalized());
    const cv::Scalar body = in_contact ? cv::Scalar(60, 220, 60) : cv::Scalar(200, 200, 200);
    if (tip && top) cv::line(out, *tip, *top, cv::Scalar(90, 90, 90), 7, cv::LINE_AA);
    if (tip && top) cv::line(out, *tip, *top, body, 3, cv::LINE_AA);
    if (tip) cv::circle(out, *tip, 5, body, cv::FILLED, cv::LINE_AA);
  };
  if (overlay.has_tool) draw_tool(overlay.tool_C, overlay.tool_in_contact);
  for (const Eigen::Vector3d& tool : overlay.more_tools_C)
    if (tool.allFinite()) draw_tool(tool, false);
  // The proximity bar along the top: longer and redder as the tool approaches.
  if (!overlay.region_C.empty()) {
    const int height = std::max(8, out.rows / 30), margin = 6;
    const cv::Rect frame(margin, margin, out.cols - 2 * margin, height);
    cv::rectangle(out, frame, cv::Scalar(40, 40, 40), cv::FILLED);
    const double t = std::isfinite(overlay.proximity_m)
                         ? std::clamp(overlay.proximity_m / overlay.full_scale_m, 0.0, 1.0)
                         : 1.0;
    const int length = static_cast<int>(std::lround((1 - t) * frame.width));
    if (length > 0) {
      const cv::Vec3b c = ProximityColour(t);
      cv::rectangle(out, cv::Rect(frame.x, frame.y, length, frame.height),
                    cv::Scalar(c[0], c[1], c[2]), cv::FILLED);
    }
    cv::rectangle(out, frame, cv::Scalar(220, 220, 220), 1);
    char label[64];
    if (std::isfinite(overlay.proximity_m) && overlay.proximity_m <= 0) {
      std::snprintf(label, sizeof label, "touching the safety area");
    } else if (std::isfinite(overlay.proximity_m)) {
      std::snprintf(label, sizeof label, "%.1f mm", overlay.proximity_m * 1e3);
    } else {
      std::snprintf(label, sizeof label, "far");
    }
    cv::putText(out, label, cv::Point(frame.x + 4, frame.y + frame.height + 16),
                cv::FONT_HERSHEY_SIMPLEX, 0.5, cv::Scalar(240, 240, 240), 1, cv::LINE_AA);
  }
  if (!overlay.warning.empty()) {
    const int height = 24;
    const cv::Rect band(0, std::max(0, out.rows - height), out.cols, std::min(height, out.rows));
    cv::rectangle(out, band, cv::Scalar(30, 30, 30), cv::FILLED);
    cv::putText(out, overlay.warning, cv::Point(6, band.y + band.height - 7),
                cv::FONT_HERSHEY_SIMPLEX, 0.5, kWarningBgr, 1, cv::LINE_AA);
  }
  return out;
}

}  // namespace keepout
