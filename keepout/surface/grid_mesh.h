#pragma once

#include <cstdint>
#include <vector>

#include <Eigen/Core>

#include "keepout/cloud/point_cloud.h"
#include "keepout/cloud/triangle_mesh.h"

namespace keepout {

struct GridMeshParams {
  /// A triangle whose corners' depths differ by more than this fraction of the nearest one spans a
  /// depth discontinuity (an artery in front of the kidney, a tool in front of tissue): left out.
  double max_relative_jump = 0.05;
  Eigen::Vector3d camera_origin_C = Eigen::Vector3d::Zero();  ///< faces and normals face it
};

/// Thesis §3.4.3, the fast option: the selected region of an organised cloud meshed along its
/// pixel grid. Each 2x2 pixel quad whose four points are selected and valid gives two triangles
/// (split along the shorter diagonal); a quad with three gives one, so the selection's boundary
/// is followed to the pixel. No triangle spans a depth jump. Every face, and each vertex normal
/// (the area-weighted mean of its faces'), faces the camera. Vertices are the used points only.
/// @param selected point indices (empty: every point).
/// @throws InputError if the cloud is not organised or an index is out of range.
TriangleMesh TriangulateGrid(const PointCloud& cloud, const std::vector<std::uint32_t>& selected,
                             const GridMeshParams& params = {});

/// The same into `mesh`, reusing its storage (a lasso drawn again pays no new allocation).
void TriangulateGrid(const PointCloud& cloud, const std::vector<std::uint32_t>& selected,
                     const GridMeshParams& params, TriangleMesh& mesh);

}  // namespace keepout
