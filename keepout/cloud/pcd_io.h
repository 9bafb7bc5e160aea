#pragma once

// PCD point clouds (the Point Cloud Library's format), organisation kept.

#include <cstddef>
#include <filesystem>
#include <string>

#include "keepout/cloud/point_cloud.h"

namespace keepout {

enum class PcdFormat { kAscii, kBinary };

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

/// Decompresses LZF (the codec of PCD's binary_compressed).
/// @throws InputError if the data is corrupt or does not decompress to exactly `size` bytes.
std::string LzfDecompress(const std::string& compressed, std::size_t size);

}  // namespace keepout
