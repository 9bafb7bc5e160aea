#pragma once

#include <filesystem>
#include <string>

#include "keepout/cloud/pcd_io.h"
#include "keepout/cloud/ply_io.h"
#include "keepout/cloud/point_cloud.h"

namespace keepout {

// Point cloud files by extension. Each format has its header (ply_io.h, pcd_io.h; meshes in
// mesh_io.h). No Debian package reads PLY and PCD while keeping a PCD's WIDTH x HEIGHT
// organisation (Open3D's reader flattens it and drops NaN points; PCL is too heavy for the
// library), so these readers are ours. They load what PCL, Open3D, MeshLab and trimesh write.

/// Reads or writes by extension (.ply or .pcd, any case).
/// @throws InputError for another extension.
PointCloud ReadPointCloud(const std::filesystem::path& path);
void WritePointCloud(const std::filesystem::path& path, const PointCloud& cloud);
/// The bytes WritePointCloud would write to `path` (its extension picks the format).
std::string FormatPointCloud(const std::filesystem::path& path, const PointCloud& cloud);

}  // namespace keepout
