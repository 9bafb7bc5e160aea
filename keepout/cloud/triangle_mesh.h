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

/// Reads a PLY's vertices and faces; polygons with more than 3 corners are split into a fan.
/// A PLY without a face element gives a mesh without triangles.
/// @throws InputError naming the file and the problem.
TriangleMesh ReadPlyMesh(const std::filesystem::path& path);
TriangleMesh ParsePlyMesh(const std::string& bytes, const std::string& source = "PLY");

/// Reads a mesh by its extension: .ply, .obj (v, vn, f; polygons split into fans; negative
/// indices) or .stl (ascii or binary; coincident corners merged into shared vertices).
/// @throws InputError naming the file, the line or the problem.
TriangleMesh ReadMesh(const std::filesystem::path& path);
TriangleMesh ParseObj(const std::string& text, const std::string& source = "OBJ");
TriangleMesh ParseStl(const std::string& bytes, const std::string& source = "STL");
TriangleMesh ParseLegacyVtk(const std::string& bytes, const std::string& source = "VTK");

/// Writes a mesh by its extension (.ply binary little-endian with normals if any, .obj, .stl
/// binary), atomically. @throws InputError for another extension.
void WriteMesh(const std::filesystem::path& path, const TriangleMesh& mesh);
std::string FormatPlyMesh(const TriangleMesh& mesh);
std::string FormatObj(const TriangleMesh& mesh);
std::string FormatStl(const TriangleMesh& mesh);

}  // namespace keepout
