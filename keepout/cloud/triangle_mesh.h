#pragma once

#include <array>
#include <cstdint>
#include <filesystem>
#include <string>
#include <vector>

#include <Eigen/Core>

namespace keepout {

/// A triangle mesh in metres: vertices and triangles of vertex indices.
struct TriangleMesh {
  std::vector<Eigen::Vector3f> vertices;
  std::vector<std::array<std::uint32_t, 3>> triangles;

  /// @throws InputError naming the first triangle with an index out of range.
  void Validate() const;
};

/// Reads a PLY's vertices and faces; polygons with more than 3 corners are split into a fan.
/// A PLY without a face element gives a mesh without triangles.
/// @throws InputError naming the file and the problem.
TriangleMesh ReadPlyMesh(const std::filesystem::path& path);
TriangleMesh ParsePlyMesh(const std::string& bytes, const std::string& source = "PLY");

}  // namespace keepout
