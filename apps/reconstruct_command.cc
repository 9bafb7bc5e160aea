// `keepout reconstruct`: a cloud (or a selection of one) to a triangle mesh.

#include <chrono>
#include <cmath>
#include <cstdio>
#include <limits>
#include <string>
#include <vector>

#include "apps/commands.h"

#include "keepout/camera/camera_yaml.h"
#include "keepout/cloud/cloud_io.h"
#include "keepout/cloud/triangle_mesh.h"
#include "keepout/common/error.h"
#include "keepout/surface/grid_mesh.h"

namespace keepout::apps {
namespace {

// An unorganised cloud in the camera's frame put back on the camera's pixel grid: each pixel
// keeps its nearest point.
PointCloud Organise(const PointCloud& cloud, const CameraModel& camera) {
  const std::size_t w = static_cast<std::size_t>(camera.width),
                    h = static_cast<std::size_t>(camera.height);
  std::vector<Eigen::Vector3f> grid(w * h, Eigen::Vector3f::Constant(NAN));
  for (const Eigen::Vector3f& p : cloud.points) {
    if (!IsValidCameraPoint(p)) continue;
    const Eigen::Vector2d pixel = camera.Project(p.cast<double>());
    if (!camera.InImage(pixel)) continue;
    const auto c = static_cast<std::size_t>(std::lround(pixel.x())),
               r = static_cast<std::size_t>(std::lround(pixel.y()));
    Eigen::Vector3f& cell = grid[std::min(r, h - 1) * w + std::min(c, w - 1)];
    if (!cell.allFinite() || p.squaredNorm() < cell.squaredNorm()) cell = p;
  }
  return PointCloud::Organized(w, h, std::move(grid));
}

}  // namespace

int RunReconstruct(const ReconstructOptions& options) {
  if (options.method != "grid") {
    throw InputError("--method " + options.method +
                     ": this build reconstructs with the organised grid only (--method grid); "
                     "Poisson is not available yet");
  }
  PointCloud cloud = ReadPointCloud(options.cloud_path);
  if (!options.camera_path.empty()) {
    const CameraModel camera = ReadCameraYaml(options.camera_path);
    const bool fits = cloud.organized() && cloud.width == static_cast<std::size_t>(camera.width) &&
                      cloud.height == static_cast<std::size_t>(camera.height);
    if (!fits) cloud = Organise(cloud, camera);
  }
  if (!cloud.organized()) {
    throw InputError(options.cloud_path +
                     ": --method grid needs an organised cloud (a PCD with WIDTH x HEIGHT, or a "
                     "PLY keepout wrote), or --camera to put the points on its pixel grid");
  }
  const auto start = std::chrono::steady_clock::now();
  const TriangleMesh mesh = TriangulateGrid(cloud, {});
  const double ms =
      std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - start).count();
  if (mesh.triangles.empty()) {
    throw InputError(options.cloud_path + ": no 2x2 pixel quad has three valid points to mesh");
  }
  WriteMesh(options.out_path, mesh);
  std::size_t valid = 0;
  for (const auto& p : cloud.points) valid += IsValidCameraPoint(p) ? 1 : 0;
  if (options.json) {
    std::printf("{\"points\": %zu, \"vertices\": %zu, \"faces\": %zu, \"reconstruct_ms\": %.3f}\n",
                valid, mesh.vertices.size(), mesh.triangles.size(), ms);
  } else {
    std::printf("%zu points -> %zu vertices, %zu triangles in %.2f ms -> %s\n", valid,
                mesh.vertices.size(), mesh.triangles.size(), ms, options.out_path.c_str());
  }
  return 0;
}

}  // namespace keepout::apps
