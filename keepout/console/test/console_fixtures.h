#pragma once

// Fixtures of the console tests: a flat tissue plane, and the master pose that puts the pointer
// on a pixel.

#include <memory>
#include <vector>

#include <Eigen/Core>

#include "keepout/console/console_session.h"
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

}  // namespace keepout::testing
