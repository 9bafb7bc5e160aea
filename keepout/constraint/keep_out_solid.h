#pragma once

#include <cstdint>
#include <memory>
#include <string_view>
#include <vector>

#include "keepout/camera/camera_model.h"
#include "keepout/cloud/point_cloud.h"
#include "keepout/cloud/triangle_mesh.h"
#include "keepout/constraint/mesh_volume.h"

namespace keepout {

struct KeepOutSolidParams {
  double thickness_m = 0.020;  ///< how far behind the surface the solid reaches, along each ray
  /// The surface's grid takes every n-th pixel of every n-th row (PCL OrganizedFastMesh's
  /// "triangle pixel size"): n^2 times fewer triangles, so the solid is built and made live in the
  /// loop about n^2 times sooner. Its vertices are still the cloud's own points; what it costs is
  /// resolution: the outline follows the lasso to within n pixels instead of one, and the surface
  /// between samples is flat over n pixels (README "Measured" gives the distances it changes).
  int pixel_step = 1;
  static constexpr int kMaxPixelStep = 16;

  /// @throws InputError naming the bad setting.
  /// @throws InputError "WHERE.thickness_m must be finite and > 0, got ..." (the node config
  ///        sets it from haptics.thickness_m), or "WHERE.pixel_step must be a whole number in
  ///        [1, 16], got ...".
  void Validate(std::string_view where = "haptics") const;
};

/// The keep-out solid of DESIGN §2 as a closed, consistently wound triangle mesh (outward
/// normals): the selected surface facing the camera, the walls swept by the camera rays through
/// the selection's outline down to `thickness` behind the surface, and the bottom cap.
///
/// The surface is the organised cloud's pixel grid over the selected pixels: pixel centres are
/// vertices, a 2 x 2 block with all four corners selected gives two triangles and one with three
/// gives one, so the outline follows the lasso to within a pixel (0.1 mm at 80 mm for the
/// nephrectomy's endoscope). With params.pixel_step n > 1 the grid is that of pixels (n c, n r):
/// the selected pixels on it, and the camera seeing it (intrinsics divided by n). A hole in the
/// selection whose pixels all lack depth is a hole in the cloud, not in the lasso: its pixels are
/// filled (depth interpolated from the rim, position on the camera's own ray), so the wall has no
/// gap there. A pixel where the outline pinches (two fans of triangles meeting at one vertex) gets
/// its neighbours added, so the mesh is a manifold and every closest-point sign is exact. Each
/// bottom vertex is its top vertex pushed along its own camera ray to depth z + thickness, so each
/// wall quad is planar and contains the camera centre's rays.
///
/// @param camera the organised cloud's own camera (pixel (col, row) is point (row, col)).
/// @throws InputError if the cloud is not organised or does not match the camera, an index is out
///         of range or not a valid point, or the selection makes no triangle.
TriangleMesh KeepOutSolidMesh(const PointCloud& cloud, const CameraModel& camera,
                              const std::vector<std::uint32_t>& indices,
                              const KeepOutSolidParams& params = {});

namespace internal {
/// KeepOutSolidMesh's work, done in a window round the selection `first_margin` (>= 1) pixels
/// wider on each side, widened 4x until the pinches' mending fits (at most the image). Every
/// margin gives the same mesh; tests compare small margins with the whole image.
TriangleMesh KeepOutSolidMeshInWindow(const PointCloud& cloud, const CameraModel& camera,
                                      const std::vector<std::uint32_t>& indices,
                                      const KeepOutSolidParams& params, int first_margin);
}  // namespace internal

/// The same solid from an unorganised selection: each point goes to its pixel in `camera` (the
/// nearest point wins where several share one), then as above.
TriangleMesh KeepOutSolidMeshFromPoints(const std::vector<Eigen::Vector3f>& points_C,
                                        const CameraModel& camera,
                                        const KeepOutSolidParams& params = {});

/// Closes a single-view surface patch (a grid or Poisson mesh seen from the camera at the
/// origin) the same way: walls along its boundary edges down to `thickness` behind it, and the
/// bottom cap. Faces are first wound to face the camera.
/// @throws InputError if the patch is not an edge-manifold (an edge with more than two faces, or
///         a vertex where two fans meet) or has a vertex at z <= 0.
TriangleMesh CloseSurfacePatch(const TriangleMesh& patch, const KeepOutSolidParams& params = {});

/// The closed solid as a safety volume (MeshVolume with the winding as "out": exact closest
/// points and pseudo-normals, d < 0 inside).
std::unique_ptr<MeshVolume> MakeKeepOutSolid(const TriangleMesh& closed_solid);

}  // namespace keepout
