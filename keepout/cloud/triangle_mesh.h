#pragma once

#include <array>
#include <cstdint>
#include <vector>

#include <Eigen/Core>

namespace keepout {

/// A triangle mesh in metres: vertices and triangles of vertex indices.
struct TriangleMesh {
  std::vector<Eigen::Vector3f> vertices;
  std::vector<std::array<std::uint32_t, 3>> triangles;
  std::vector<Eigen::Vector3f> normals;  ///< empty, or one per vertex

  /// @throws InputError naming the first triangle with an index out of range, or a normals list
  ///         of the wrong length.
  void Validate() const;

  /// Sets each vertex normal to the area-weighted mean of its faces' normals (following the
  /// triangles' winding); a vertex without faces gets NaN.
  void ComputeVertexNormals();

  /// The volume the triangles enclose by the divergence theorem, Σ a·(b × c) / 6: positive for a
  /// closed mesh wound counter-clockwise seen from outside, negative for the opposite winding.
  double SignedVolume() const;
};

}  // namespace keepout
