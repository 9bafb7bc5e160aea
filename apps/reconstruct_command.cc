// `keepout reconstruct`: a cloud (or a selection of one) to a triangle mesh.

#include <chrono>
#include <cmath>
#include <cstdio>
#include <limits>
#include <memory>
#include <string>
#include <vector>

#include "apps/commands.h"
#include "apps/poisson_samples.h"

#include "keepout/camera/camera_yaml.h"
#include "keepout/cloud/cloud_io.h"
#include "keepout/cloud/mesh_io.h"
#include "keepout/common/error.h"
#include "keepout/constraint/point_set_volume.h"
#include "keepout/surface/grid_mesh.h"
#include "keepout/surface/poisson.h"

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

// Screened Poisson on the cloud's finite points. Normals: the cloud's own, or estimated by the
// safety-volume code (turned towards the camera at the origin), which also gives each sample's
// spacing, and so its area.
TriangleMesh ReconstructWithPoisson(const PointCloud& cloud, const ReconstructOptions& options,
                                    std::size_t* used) {
  std::vector<Eigen::Vector3f> points, normals;
  std::vector<float> areas;
  std::vector<std::uint32_t> finite;
  for (std::uint32_t i = 0; i < cloud.size(); ++i) {
    if (cloud.points[i].allFinite()) finite.push_back(i);
  }
  *used = finite.size();
  if (finite.size() < kPoissonMinPoints) {
    throw InputError(options.cloud_path + ": " + std::to_string(finite.size()) +
                     " finite points; Poisson reconstruction needs at least " +
                     std::to_string(kPoissonMinPoints));
  }
  for (const std::uint32_t i : finite) points.push_back(cloud.points[i]);
  if (cloud.has_normals()) {
    for (const std::uint32_t i : finite) normals.push_back(cloud.normals[i]);
  } else {
    // Both volumes number their normals in the order of `finite`.
    const std::unique_ptr<PointSetVolume> volume =
        cloud.organized() ? PointSetVolume::FromOrganisedSelection(cloud, finite)
                          : std::make_unique<PointSetVolume>(points);
    PoissonSamples samples = SamplesFromVolume(points, *volume);
    points = std::move(samples.points);
    normals = std::move(samples.normals);
    areas = std::move(samples.areas_m2);
    *used = points.size();
  }
  const PoissonParams& params = options.poisson;
  if (!(params.trim_distance_m >= 0) || !std::isfinite(params.trim_distance_m)) {
    throw InputError("--trim-mm " + std::to_string(params.trim_distance_m * 1e3) +
                     ": expected >= 0");
  }
  return ReconstructPoisson(points, normals, areas, params);
}

int RunReconstruct(const ReconstructOptions& options) {
  PointCloud cloud = ReadPointCloud(options.cloud_path);
  const auto start = std::chrono::steady_clock::now();
  TriangleMesh mesh;
  std::size_t points = 0;
  if (options.method == MeshMethod::kPoisson) {
    mesh = ReconstructWithPoisson(cloud, options, &points);
    if (mesh.triangles.empty()) {
      throw InputError(options.cloud_path + ": the Poisson surface has no face within --trim-mm " +
                       std::to_string(options.poisson.trim_distance_m * 1e3) + " of the points");
    }
  } else {
    if (!options.camera_path.empty()) {
      const CameraModel camera = ReadCameraYaml(options.camera_path);
      const bool fits = cloud.organized() &&
                        cloud.width == static_cast<std::size_t>(camera.width) &&
                        cloud.height == static_cast<std::size_t>(camera.height);
      if (!fits) cloud = Organise(cloud, camera);
    }
    if (!cloud.organized()) {
      throw InputError(options.cloud_path +
                       ": --method grid needs an organised cloud (a PCD with WIDTH x HEIGHT, or "
                       "a PLY keepout wrote), or --camera to put the points on its pixel grid; "
                       "--method poisson takes any cloud");
    }
    mesh = TriangulateGrid(cloud, {});
    if (mesh.triangles.empty()) {
      throw InputError(options.cloud_path + ": no 2x2 pixel quad has three valid points to mesh");
    }
    for (const auto& p : cloud.points) points += IsValidCameraPoint(p) ? 1 : 0;
  }
  const double ms =
      std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - start).count();
  WriteMesh(options.out_path, mesh);
  if (options.json) {
    std::printf("{\"points\": %zu, \"vertices\": %zu, \"faces\": %zu, \"reconstruct_ms\": %.3f}\n",
                points, mesh.vertices.size(), mesh.triangles.size(), ms);
  } else {
    std::printf("%zu points -> %zu vertices, %zu triangles (%s) in %.2f ms -> %s\n", points,
                mesh.vertices.size(), mesh.triangles.size(), options.method == MeshMethod::kPoisson ? "poisson" : "grid", ms,
                options.out_path.c_str());
  }
  return 0;
}

}  // namespace keepout::apps
