#pragma once

#include <filesystem>
#include <string>

#include "keepout/cloud/point_cloud.h"

namespace keepout {

// Point cloud files. No Debian package reads PLY and PCD while keeping a PCD's WIDTH x HEIGHT
// organisation (Open3D's reader flattens it and drops NaN points; PCL is too heavy for the
// library), so these readers are ours. They load what PCL, Open3D, MeshLab and trimesh write.

enum class PlyFormat { kAscii, kBinaryLittleEndian };
enum class PcdFormat { kAscii, kBinary };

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

/// Reads PCD (v.5 and v0.7 headers; DATA ascii, binary or binary_compressed). WIDTH x HEIGHT is
/// kept, so an organised cloud stays organised. Fields x y z, normal_x normal_y normal_z, and rgb
/// or rgba are read; others are skipped.
/// @throws InputError naming the file and the problem.
PointCloud ReadPcd(const std::filesystem::path& path);
PointCloud ParsePcd(const std::string& bytes, const std::string& source = "PCD");

/// Writes PCD v0.7 (atomically), with rgb packed into a float as PCL does.
void WritePcd(const std::filesystem::path& path, const PointCloud& cloud,
              PcdFormat format = PcdFormat::kBinary);
std::string FormatPcd(const PointCloud& cloud, PcdFormat format = PcdFormat::kBinary);

/// Reads or writes by extension (.ply or .pcd, any case).
/// @throws InputError for another extension.
PointCloud ReadPointCloud(const std::filesystem::path& path);
void WritePointCloud(const std::filesystem::path& path, const PointCloud& cloud);
/// The bytes WritePointCloud would write to `path` (its extension picks the format).
std::string FormatPointCloud(const std::filesystem::path& path, const PointCloud& cloud);

/// Decompresses LZF (the codec of PCD's binary_compressed).
/// @throws InputError if the data is corrupt or does not decompress to exactly `size` bytes.
std::string LzfDecompress(const std::string& compressed, std::size_t size);

}  // namespace keepout
