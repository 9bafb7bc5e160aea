#pragma once

// Mesh files: OBJ, STL (ascii and binary), legacy VTK POLYDATA and PLY meshes, read into and
// written from TriangleMesh. Ours for the same reason as the cloud readers (cloud_io.h): no
// light Debian package reads them all, and each reader must refuse hostile input (read_limits.h).

#include <filesystem>
#include <string>

#include "keepout/cloud/ply_io.h"
#include "keepout/cloud/triangle_mesh.h"

namespace keepout {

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
