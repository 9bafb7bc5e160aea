#pragma once

// Fixtures of the console tests: a flat tissue plane, and the master pose that puts the pointer
// on a pixel.

#include <algorithm>
#include <cmath>
#include <memory>
#include <vector>

#include <Eigen/Core>

#include "keepout/console/console_session.h"
#include "keepout/console/live_console.h"
#include "keepout/pointer/master_workspace.h"

namespace keepout::testing {

// A flat tissue plane at z = 0.1 m filling a 64 x 48 pinhole image.
inline std::shared_ptr<CloudFrame> FlatFrame(double t, double z = 0.1) {
  auto frame = std::make_shared<CloudFrame>();
  frame->camera = CameraModel::Pinhole(64, 48, 60, 60, 31.5, 23.5);
  std::vector<Eigen::Vector3f> points;
  for (int v = 0; v < 48; ++v)
    for (int u = 0; u < 64; ++u)
      points.emplace_back(static_cast<float>((u - 31.5) / 60 * z),
                          static_cast<float>((v - 23.5) / 60 * z), static_cast<float>(z));
  frame->cloud = PointCloud::Organized(64, 48, std::move(points));
  frame->time_s = t;
  return frame;
}

// The master position (HRSV: x to the operator's left, y up) that places the pointer at pixel
// (u, v) of a width x height image (64 x 48 by default), by the inverse of thesis appendix A.2-A.3
// on the default workspace: the left image border is the workspace's largest x.
inline Eigen::Vector3d MasterAt(double u, double v, int width = 64, int height = 48) {
  const MasterWorkspace w = MasterWorkspace::LeftMtm();
  const double nx = u / (width - 1) * 2 - 1, ny = 1 - v / (height - 1) * 2;
  return {w.x_max_m - (nx + 1) / 2 * (w.x_max_m - w.x_min_m),
          w.y_min_m + (ny + 1) / 2 * (w.y_max_m - w.y_min_m), 0};
}

// Draws `outline` (pixels of a width x height image) with the master through a live console, as
// a surgeon traces it: pointer mode at t, the gripper closed at the first vertex, the outline
// traced in 2 px steps 1 ms apart back to its start, the gripper opened. Returns the console's
// time after the drawing.
inline double TraceOutline(LiveConsole& console, const std::vector<Eigen::Vector2d>& outline,
                           double t, int width, int height) {
  console.OnPedal(t, Pedal::kPointer, PedalEvent::kTapped);
  console.OnMasterPose(t += 0.001, MasterAt(outline[0].x(), outline[0].y(), width, height));
  console.OnGripper(t, 0.1);
  for (std::size_t i = 0; i <= outline.size(); ++i) {
    const Eigen::Vector2d a = outline[i % outline.size()], b = outline[(i + 1) % outline.size()];
    const int steps = std::max(1, static_cast<int>(std::ceil((b - a).norm() / 2)));
    for (int s = 1; s <= steps; ++s) {
      const Eigen::Vector2d p = a + (b - a) * (static_cast<double>(s) / steps);
      console.OnMasterPose(t += 0.001, MasterAt(p.x(), p.y(), width, height));
    }
  }
  console.OnGripper(t, 0.6);
  console.OnMasterPose(t += 0.001, MasterAt(outline[0].x(), outline[0].y(), width, height));
  return t;
}

}  // namespace keepout::testing
