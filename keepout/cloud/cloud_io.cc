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

std::string LzfDecompress(const std::string& compressed, std::size_t size) {
  // LZF: a control byte c < 32 starts a literal run of c + 1 bytes; otherwise it is a back
  // reference of length (c >> 5) + 2 (7 means: add the next byte) at distance
  // ((c & 31) << 8) + next byte + 1.
  std::string out(size, '\0');
  const auto* in = reinterpret_cast<const unsigned char*>(compressed.data());
  const std::size_t in_size = compressed.size();
  std::size_t ip = 0, op = 0;
  auto corrupt = [&](const char* what) {
    return InputError(std::string("binary_compressed data is corrupt (") + what + " at byte " +
                      std::to_string(ip) + ")");
  };
  while (ip < in_size) {
    const unsigned ctrl = in[ip++];
    if (ctrl < 32) {
      const std::size_t length = ctrl + 1;
      if (ip + length > in_size) throw corrupt("literal past the input");
      if (op + length > size) throw corrupt("literal past the output");
      std::memcpy(out.data() + op, in + ip, length);
      ip += length;
      op += length;
    } else {
      std::size_t length = ctrl >> 5;
      if (length == 7) {
        if (ip >= in_size) throw corrupt("missing length byte");
        length += in[ip++];
      }
      if (ip >= in_size) throw corrupt("missing distance byte");
      const std::size_t distance = ((ctrl & 31u) << 8) + in[ip++] + 1;
      if (distance > op) throw corrupt("reference before the start");
      length += 2;
      if (op + length > size) throw corrupt("reference past the output");
      for (std::size_t k = 0; k < length; ++k, ++op) out[op] = out[op - distance];
    }
  }
  if (op != size)
    throw InputError("binary_compressed data is corrupt (decompressed " + std::to_string(op) +
                     " of " + std::to_string(size) + " bytes)");
  return out;
}

}  // namespace keepout
