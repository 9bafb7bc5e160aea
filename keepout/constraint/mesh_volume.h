#pragma once

#include <array>
#include <cmath>
#include <cstdint>
#include <vector>

#include <Eigen/Core>

#include "keepout/cloud/triangle_mesh.h"
#include "keepout/constraint/safety_volume.h"
#include "keepout/proximity/mesh_index.h"

namespace keepout {

/// A safety volume made of a triangle mesh (a reconstructed surface, or an organ model).
///
/// The closest point is exact (MeshIndex). The sign of d comes from the angle-weighted
/// pseudo-normal of the feature c lies on (Bærentzen & Aanæs 2005): the face's normal inside a
/// triangle, the sum of the two faces' normals on an edge, the angle-weighted sum on a vertex.
/// That sign is exact for a closed, consistently wound mesh, and for an open patch wherever the
/// tool is in front of or behind it. Where c lies on the patch's boundary and the tool is off
/// to the side of the surface (past the edge), there is no surface: d = +inf, no force, exactly
/// as for a point-set volume.
class MeshVolume final : public SafetyVolume {
 public:
  enum class Orientation {
    kTowardsCamera,  ///< each face's normal is flipped to face the camera: single-view patches
    kWinding,        ///< the mesh's own counter-clockwise winding is "out": closed organ models
  };

  /// Zero-area triangles are left out. The index and the faces' pseudo-normals are built side
  /// by side on `threads` threads (0: up to two, as the machine has them); the volume is the
  /// same whatever the count. Never on the haptic thread (it allocates and starts threads).
  /// @throws InputError for a mesh that indexes a vertex out of range, has a non-finite vertex,
  /// or has no triangle of non-zero area.
  explicit MeshVolume(const TriangleMesh& mesh,
                      const Eigen::Vector3d& camera_origin_C = Eigen::Vector3d::Zero(),
                      Orientation orientation = Orientation::kTowardsCamera, int threads = 0);

  SurfaceQuery Query(const Eigen::Vector3d& x_C) const noexcept override {
    return QueryNear(x_C, SurfaceQuery::kNoFeature);
  }
  /// `feature` is the triangle c lies on.
  SurfaceQuery QueryNear(const Eigen::Vector3d& x_C, std::uint32_t hint) const noexcept override;
  /// Exact (QueryNear) on an open patch, whose edges decide where there is a surface at all.
  double ClearanceNear(const Eigen::Vector3d& x_C, std::uint32_t* hint,
                       double relative_slack) const noexcept override;

  /// On a closed mesh, MeshIndex::AnyWithin; an open patch cannot tell (false).
  bool NoBoundaryWithin(const Eigen::Vector3d& x_C, double radius,
                        std::uint32_t hint) const noexcept override {
    return boundary_edges_ == 0 && std::isfinite(radius) && radius >= 0 &&
           x_C.allFinite() && index_.triangle_count() > 0 && !index_.AnyWithin(x_C, radius, hint);
  }

  /// A closed mesh: the box of its vertices. An open patch: the whole space (behind it, d < 0
  /// however far away).
  Eigen::AlignedBox3d Bounds() const noexcept override {
    return boundary_edges_ == 0 ? bounds_ : SafetyVolume::Bounds();
  }

  std::size_t triangle_count() const { return faces_.size(); }
  std::size_t boundary_edge_count() const { return boundary_edges_; }

 private:
  struct Face {
    std::array<std::uint32_t, 3> v;              // vertex indices
    Eigen::Vector3d normal;                      // unit, oriented
    std::array<Eigen::Vector3d, 3> edge_normal;  // pseudo-normal of edge (v[i], v[i+1])
    std::array<bool, 3> boundary;                // whether that edge has only this face
  };
  static TriangleMesh KeptTriangles(const TriangleMesh& mesh);
  // faces_, vertex_normal_, vertex_on_boundary_ and boundary_edges_ from mesh_.
  void BuildFaces(const Eigen::Vector3d& camera_origin_C, Orientation orientation);

  TriangleMesh mesh_;  // the non-degenerate triangles, in MeshIndex's triangle order
  MeshIndex index_;
  std::vector<Face, HugePageAllocator<Face>> faces_;  // read at random by the haptic thread
  std::vector<Eigen::Vector3d> vertex_normal_;  // angle-weighted pseudo-normals
  std::vector<char> vertex_on_boundary_;
  std::size_t boundary_edges_ = 0;
  Eigen::AlignedBox3d bounds_;  // empty until the constructor fills it
};

}  // namespace keepout
