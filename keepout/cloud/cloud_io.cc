#include "keepout/cloud/cloud_io.h"

#include <algorithm>
#include <cctype>
#include <cerrno>
#include <cstring>
#include <fstream>

#include "keepout/cloud/cloud_io_internal.h"

namespace keepout {

namespace cloud_io {

std::string ReadWholeFile(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  if (!in) throw InputError(path + ": cannot open (" + std::strerror(errno) + ")");
  in.seekg(0, std::ios::end);
  const std::streamoff size = in.tellg();
  in.seekg(0, std::ios::beg);
  std::string bytes(static_cast<std::size_t>(std::max<std::streamoff>(size, 0)), '\0');
  in.read(bytes.data(), static_cast<std::streamsize>(bytes.size()));
  if (!in) throw InputError(path + ": read error");
  return bytes;
}

}  // namespace cloud_io

namespace {

std::string Extension(const std::filesystem::path& path) {
  std::string ext = path.extension().string();
  std::transform(ext.begin(), ext.end(), ext.begin(),
                 [](unsigned char c) { return static_cast<char>(std::tolower(c)); });
  return ext;
}

}  // namespace

PointCloud ReadPointCloud(const std::filesystem::path& path) {
  const std::string ext = Extension(path);
  if (ext == ".ply") return ReadPly(path);
  if (ext == ".pcd") return ReadPcd(path);
  throw InputError(path.string() + ": unsupported point cloud format '" + ext +
                   "' (expected .ply or .pcd)");
}

void WritePointCloud(const std::filesystem::path& path, const PointCloud& cloud) {
  const std::string ext = Extension(path);
  if (ext == ".ply") return WritePly(path, cloud);
  if (ext == ".pcd") return WritePcd(path, cloud);
  throw InputError(path.string() + ": unsupported point cloud format '" + ext +
                   "' (expected .ply or .pcd)");
}

std::string FormatPointCloud(const std::filesystem::path& path, const PointCloud& cloud) {
  const std::string ext = Extension(path);
  if (ext == ".ply") return FormatPly(cloud);
  if (ext == ".pcd") return FormatPcd(cloud);
  throw InputError(path.string() + ": unsupported point cloud format '" + ext +
                   "' (expected .ply or .pcd)");
}

}  // namespace keepout
