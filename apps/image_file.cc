#include "apps/image_file.h"

#include <array>
#include <cstdint>
#include <fstream>
#include <iterator>
#include <vector>

#include <opencv2/imgcodecs.hpp>

#include "keepout/common/error.h"

namespace keepout::apps {
namespace {

// CRC-32 as the PNG specification defines it (ISO 3309, polynomial 0xEDB88320, reflected).
std::uint32_t Crc32(const std::uint8_t* data, std::size_t size) {
  static const std::array<std::uint32_t, 256> table = [] {
    std::array<std::uint32_t, 256> t{};
    for (std::uint32_t n = 0; n < 256; ++n) {
      std::uint32_t c = n;
      for (int k = 0; k < 8; ++k) c = (c & 1) ? 0xEDB88320u ^ (c >> 1) : c >> 1;
      t[n] = c;
    }
    return t;
  }();
  std::uint32_t c = 0xFFFFFFFFu;
  for (std::size_t i = 0; i < size; ++i) c = table[(c ^ data[i]) & 0xFF] ^ (c >> 8);
  return c ^ 0xFFFFFFFFu;
}

std::uint32_t BigEndian32(const std::uint8_t* p) {
  return (std::uint32_t{p[0]} << 24) | (std::uint32_t{p[1]} << 16) | (std::uint32_t{p[2]} << 8) |
         std::uint32_t{p[3]};
}

// Walks the chunks: each one's length must fit in the file and its CRC must match, up to IEND.
void CheckPng(const std::vector<std::uint8_t>& bytes, const std::string& path) {
  std::size_t at = 8;
  int chunk = 0;
  while (true) {
    if (bytes.size() - at < 12) {
      throw InputError(path + ": truncated PNG (it ends after " + std::to_string(bytes.size()) +
                       " bytes, in chunk " + std::to_string(chunk + 1) + ", before IEND)");
    }
    const std::uint32_t length = BigEndian32(&bytes[at]);
    if (length > bytes.size() - at - 12) {
      throw InputError(path + ": truncated PNG (chunk " + std::to_string(chunk + 1) + " declares " +
                       std::to_string(length) + " bytes, " + std::to_string(bytes.size() - at - 12) +
                       " are left)");
    }
    const std::uint8_t* type = &bytes[at + 4];
    if (Crc32(type, length + 4) != BigEndian32(type + 4 + length)) {
      throw InputError(path + ": corrupted PNG (the CRC of chunk " + std::to_string(chunk + 1) +
                       ", '" + std::string(type, type + 4) + "', does not match)");
    }
    if (std::string(type, type + 4) == "IEND") return;
    at += 12 + length;
    ++chunk;
  }
}

}  // namespace

cv::Mat ReadImageFile(const std::string& path, int flags) {
  std::ifstream in(path, std::ios::binary);
  if (!in) throw InputError(path + ": cannot open the image");
  const std::vector<std::uint8_t> bytes((std::istreambuf_iterator<char>(in)),
                                        std::istreambuf_iterator<char>());
  if (in.bad()) throw InputError(path + ": cannot read the image");
  static const std::uint8_t kPng[8] = {0x89, 'P', 'N', 'G', '\r', '\n', 0x1A, '\n'};
  if (bytes.size() >= 8 && std::equal(kPng, kPng + 8, bytes.begin())) CheckPng(bytes, path);
  if (bytes.size() >= 2 && bytes[0] == 0xFF && bytes[1] == 0xD8) {  // JPEG: must end in EOI
    std::size_t end = bytes.size();
    while (end > 2 && bytes[end - 1] == 0) --end;  // some writers pad with zeros
    if (end < 4 || bytes[end - 2] != 0xFF || bytes[end - 1] != 0xD9) {
      throw InputError(path + ": truncated JPEG (no end-of-image marker)");
    }
  }
  cv::Mat image;
  try {
    image = cv::imdecode(bytes, flags);
  } catch (const cv::Exception& e) {
    throw InputError(path + ": OpenCV cannot decode the image (" + e.msg + ")");
  }
  if (image.empty()) throw InputError(path + ": not an image OpenCV can read");
  return image;
}

}  // namespace keepout::apps
