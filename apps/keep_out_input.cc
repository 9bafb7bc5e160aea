#include "apps/keep_out_input.h"

#include <string>
#include <vector>

#include "apps/commands.h"

#include "keepout/camera/camera_yaml.h"
#include "keepout/cloud/cloud_io.h"
#include "keepout/common/error.h"
#include "keepout/constraint/keep_out_solid.h"
#include "keepout/selection/lasso_json.h"
#include "keepout/selection/select_points.h"
#include "keepout/surface/grid_mesh.h"

namespace keepout::apps {

TriangleMesh ReconstructWithPoisson(const PointCloud& cloud, const ReconstructOptions& options,
                                    std::size_t* used);

bool WantsSolid(const SolidSource& source, const std::string& other_input, const char* other_flag) {
  const int given =
      !source.cloud_path.empty() + !source.camera_path.empty() + !source.lasso_path.empty();
  if (given == 0) {
    if (other_input.empty()) {
      throw InputError(std::string("give ") + other_flag +
                       ", or --cloud, --camera and --lasso for the keep-out solid");
    }
    return false;
  }
  if (given != 3) throw InputError("the keep-out solid needs all of --cloud, --camera and --lasso");
  if (!other_input.empty()) {
    throw InputError(std::string(other_flag) + " and --cloud/--camera/--lasso are alternatives");
  }
  return true;
}

const char* SolidSurfaceName(SolidSurface surface) {
  switch (surface) {
    case SolidSurface::kGrid:
      return "grid";
    case SolidSurface::kPoisson:
      return "poisson";
    case SolidSurface::kPoints:
      break;
  }
  return "points";
}

TriangleMesh BuildSolidFromLasso(const SolidSource& source, std::string* summary) {
  const PointCloud cloud = ReadPointCloud(source.cloud_path);
  const CameraModel camera = ReadCameraYaml(source.camera_path);
  const Lasso lasso = ReadLassoJson(source.lasso_path);
  const SelectionResult selection = SelectPoints(cloud, camera, lasso);
  if (selection.outcome != SelectionOutcome::kSelected) throw InputError(selection.Describe());
  KeepOutSolidParams params;
  params.thickness_m = source.thickness_m;
  params.pixel_step = source.pixel_step;
  if (source.pixel_step != 1 && source.surface != SolidSurface::kPoints) {
    throw InputError(std::string("--pixel-step applies to --surface points, not ") +
                     SolidSurfaceName(source.surface));
  }
  const bool same_grid = cloud.organized() &&
                         cloud.width == static_cast<std::size_t>(camera.width) &&
                         cloud.height == static_cast<std::size_t>(camera.height);
  TriangleMesh solid;
  if (source.surface == SolidSurface::kPoints) {
    solid = same_grid ? KeepOutSolidMesh(cloud, camera, selection.indices, params)
                      : KeepOutSolidMeshFromPoints(ExtractPoints(cloud, selection.indices).points,
                                                   camera, params);
  } else if (source.surface == SolidSurface::kGrid) {
    if (!cloud.organized()) {
      throw InputError(source.cloud_path + ": --surface grid needs an organised cloud");
    }
    solid = CloseSurfacePatch(TriangulateGrid(cloud, selection.indices), params);
  } else {
    const PointCloud selected = ExtractPoints(cloud, selection.indices);
    ReconstructOptions reconstruct;
    reconstruct.cloud_path = source.cloud_path;
    reconstruct.method = MeshMethod::kPoisson;
    reconstruct.poisson.time_budget_s = source.poisson_budget_s;
    std::size_t used = 0;
    solid = CloseSurfacePatch(ReconstructWithPoisson(selected, reconstruct, &used), params);
  }
  if (summary) {
    *summary = std::to_string(selection.indices.size()) + " points selected, " +
               SolidSurfaceName(source.surface) + " surface, keep-out solid of " +
               std::to_string(solid.triangles.size()) + " triangles";
  }
  return solid;
}

}  // namespace keepout::apps
