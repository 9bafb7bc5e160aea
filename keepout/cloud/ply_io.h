#pragma once

// PLY point clouds and meshes (Greg Turk's format, as PCL, Open3D, MeshLab and trimesh write it).

#include <filesystem>
#include <string>

#include "keepout/cloud/point_cloud.h"
#include "keepout/cloud/triangle_mesh.h"

namespace keepout {

enum class PlyFormat { kAscii, kBinaryLittleEndian };

/// Reads PLY: ascii, binary_little_endian or binary_big_endian; the vertex element's x, y, z
/// (float or double), optional normals (nx ny nz) and colours (red green blue). Other elements
/// (faces) and properties are skipped. A `comment keepout organized W H` line restores an
/// organised cloud (see WritePly).
/// @throws InputError naming the file and the problem (bad header, truncated data, bad number).
PointCloud ReadPly(const std::filesystem::path& path);
PointCloud ParsePly(const std::string& bytes, const std::string& source = "PLY");

/// Writes PLY (atomically). Organised clouds keep their NaN points, in row-major order, and the
/// size in a `comment keepout organized W H` line.
void WritePly(const std::filesystem::path& path, const PointCloud& cloud,
              PlyFormat format = PlyFormat::kBinaryLittleEndian);
std::string FormatPly(const PointCloud& cloud, PlyFormat format = PlyFormat::kBinaryLittleEndian);

/// Reads a PLY's vertices and faces; polygons with more than 3 corners are split into a fan.
/// A PLY without a face element gives a mesh without triangles.
/// @throws InputError naming the file and the problem.
TriangleMesh ReadPlyMesh(const std::filesystem::path& path);
TriangleMesh ParsePlyMesh(const std::string& bytes, const std::string& source = "PLY");

}  // namespace keepout
