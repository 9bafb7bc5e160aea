#include <bit>
#include <cmath>
#include <cstdio>
#include <optional>
#include <sstream>

#include "keepout/cloud/pcd_io.h"
#include "keepout/cloud/cloud_io_internal.h"
#include "keepout/common/atomic_file.h"
#include "keepout/common/read_limits.h"

namespace keepout {
namespace {

using cloud_io::Scalar;

struct PcdField {
  std::string name;
  std::size_t size = 4;
  char type = 'F';
  std::size_t count = 1;
  Scalar scalar = Scalar::kF32;
  std::size_t offset = 0;  // byte offset in a binary record
};

enum class PcdData { kAscii, kBinary, kCompressed };

struct PcdHeader {
  std::vector<PcdField> fields;
  std::size_t width = 0, height = 0, points = 0;
  bool have_width = false, have_height = false, have_points = false;
  PcdData data = PcdData::kAscii;
  std::size_t body_offset = 0;
  std::size_t record_size = 0;
};

std::optional<Scalar> PcdScalar(char type, std::size_t size) {
  struct Entry {
    char type;
    std::size_t size;
    Scalar scalar;
  };
  static constexpr Entry kTable[] = {
      {'F', 4, Scalar::kF32}, {'F', 8, Scalar::kF64}, {'I', 1, Scalar::kI8}, {'I', 2, Scalar::kI16},
      {'I', 4, Scalar::kI32}, {'I', 8, Scalar::kI64}, {'U', 1, Scalar::kU8}, {'U', 2, Scalar::kU16},
      {'U', 4, Scalar::kU32}, {'U', 8, Scalar::kU64}};
  for (const Entry& e : kTable) {
    if (e.type == type && e.size == size) return e.scalar;
  }
  return std::nullopt;
}

PcdHeader ParseHeader(const std::string& bytes) {
  PcdHeader header;
  std::vector<std::string> names, types;
  std::vector<std::size_t> sizes, counts;
  std::size_t pos = 0;
  int line_number = 0;
  bool have_data = false;
  while (!have_data) {
    std::size_t end = bytes.find('\n', pos);
    if (end == std::string::npos) {
      if (pos >= bytes.size()) throw InputError("header has no DATA line");
      end = bytes.size();
    }
    const std::string_view line = std::string_view(bytes).substr(pos, end - pos);
    pos = std::min(end + 1, bytes.size());
    ++line_number;
    const auto words = cloud_io::Words(line);
    if (words.empty() || words[0].front() == '#') continue;
    const std::string key(words[0]);
    const std::string where = "header line " + std::to_string(line_number) + " (" + key + "): ";
    auto counts_of = [&](std::vector<std::size_t>* out) {
      for (std::size_t i = 1; i < words.size(); ++i) {
        std::size_t v;
        if (!cloud_io::ParseCount(words[i], &v))
          throw InputError(where + "'" + std::string(words[i]) + "' is not a count");
        out->push_back(v);
      }
    };
    auto single = [&](std::size_t* out) {
      std::vector<std::size_t> v;
      counts_of(&v);
      if (v.size() != 1) throw InputError(where + "expected one number");
      *out = v[0];
    };
    if (key == "VERSION" || key == "VIEWPOINT") {
    } else if (key == "FIELDS" || key == "COLUMNS") {
      for (std::size_t i = 1; i < words.size(); ++i) names.emplace_back(words[i]);
    } else if (key == "SIZE") {
      counts_of(&sizes);
    } else if (key == "TYPE") {
      for (std::size_t i = 1; i < words.size(); ++i) types.emplace_back(words[i]);
    } else if (key == "COUNT") {
      counts_of(&counts);
    } else if (key == "WIDTH") {
      single(&header.width);
      header.have_width = true;
    } else if (key == "HEIGHT") {
      single(&header.height);
      header.have_height = true;
    } else if (key == "POINTS") {
      single(&header.points);
      header.have_points = true;
    } else if (key == "DATA") {
      if (words.size() != 2)
        throw InputError(where + "expected ascii, binary or binary_compressed");
      if (words[1] == "ascii")
        header.data = PcdData::kAscii;
      else if (words[1] == "binary")
        header.data = PcdData::kBinary;
      else if (words[1] == "binary_compressed")
        header.data = PcdData::kCompressed;
      else
        throw InputError(where + "unknown data type '" + std::string(words[1]) + "'");
      have_data = true;
    } else {
      throw InputError(where + "unknown header entry");
    }
  }
  header.body_offset = pos;
  if (names.empty()) throw InputError("header has no FIELDS");
  if (counts.empty()) counts.assign(names.size(), 1);
  if (sizes.size() != names.size() || types.size() != names.size() ||
      counts.size() != names.size()) {
    throw InputError("header: FIELDS (" + std::to_string(names.size()) + "), SIZE (" +
                     std::to_string(sizes.size()) + "), TYPE (" + std::to_string(types.size()) +
                     ") and COUNT (" + std::to_string(counts.size()) + ") disagree");
  }
  for (std::size_t i = 0; i < names.size(); ++i) {
    PcdField f;
    f.name = names[i];
    f.size = sizes[i];
    f.count = counts[i];
    if (types[i].size() != 1 || !PcdScalar(types[i][0], f.size)) {
      throw InputError("header: field " + f.name + " has TYPE " + types[i] + " with SIZE " +
                       std::to_string(f.size));
    }
    if (f.count == 0) throw InputError("header: field " + f.name + " has COUNT 0");
    f.type = types[i][0];
    f.scalar = *PcdScalar(f.type, f.size);
    f.offset = header.record_size;
    std::size_t field_bytes = 0;
    if (!cloud_io::MultiplyCounts(f.size, f.count, &field_bytes) ||
        !cloud_io::AddCounts(header.record_size, field_bytes, &header.record_size)) {
      throw InputError("header: field " + f.name + " (SIZE " + std::to_string(f.size) +
                       " x COUNT " + std::to_string(f.count) +
                       ") makes the point record larger than any file");
    }
    header.fields.push_back(f);
  }
  if (!header.have_width) throw InputError("header has no WIDTH");
  if (!header.have_height) header.height = 1;
  std::size_t grid = 0;
  if (!cloud_io::MultiplyCounts(header.width, header.height, &grid)) {
    throw InputError("header: WIDTH x HEIGHT = " + std::to_string(header.width) + " x " +
                     std::to_string(header.height) + " is more points than any file holds");
  }
  if (!header.have_points) header.points = grid;
  CheckPointCount(header.points, "header: POINTS");
  if (grid != header.points) {
    throw InputError("header: WIDTH x HEIGHT = " + std::to_string(header.width) + " x " +
                     std::to_string(header.height) +
                     " but POINTS = " + std::to_string(header.points));
  }
  return header;
}

struct FieldMap {
  int xyz[3] = {-1, -1, -1};
  int normal[3] = {-1, -1, -1};
  int rgb = -1;
};

FieldMap MapFields(const PcdHeader& header) {
  FieldMap m;
  for (int i = 0; i < static_cast<int>(header.fields.size()); ++i) {
    const std::string& n = header.fields[i].name;
    if (n == "x")
      m.xyz[0] = i;
    else if (n == "y")
      m.xyz[1] = i;
    else if (n == "z")
      m.xyz[2] = i;
    else if (n == "normal_x")
      m.normal[0] = i;
    else if (n == "normal_y")
      m.normal[1] = i;
    else if (n == "normal_z")
      m.normal[2] = i;
    else if ((n == "rgb" || n == "rgba") && header.fields[i].size == 4)
      m.rgb = i;
  }
  if (m.xyz[0] < 0 || m.xyz[1] < 0 || m.xyz[2] < 0) throw InputError("fields have no x, y and z");
  return m;
}

// PCL packs rgb as 0x00RRGGBB in the bits of a float (or a uint32 for rgba).
std::array<std::uint8_t, 3> UnpackRgb(std::uint32_t bits) {
  return {static_cast<std::uint8_t>(bits >> 16), static_cast<std::uint8_t>(bits >> 8),
          static_cast<std::uint8_t>(bits)};
}

std::uint32_t RgbBits(const char* p) {
  std::uint32_t bits;
  std::memcpy(&bits, p, 4);
  return bits;
}

PointCloud ParseBody(const std::string& bytes, const PcdHeader& header) {
  const FieldMap m = MapFields(header);
  const bool normals = m.normal[0] >= 0 && m.normal[1] >= 0 && m.normal[2] >= 0;
  const bool colours = m.rgb >= 0;
  const std::size_t n = header.points;
  PointCloud cloud;
  cloud.width = header.width;
  cloud.height = header.height;

  // Fetches the first value of field f of point i from a record-major or field-major layout.
  auto build = [&](auto value_of, auto rgb_bits_of) {
    cloud.points.resize(n);
    if (normals) cloud.normals.resize(n);
    if (colours) cloud.colors.resize(n);
    for (std::size_t i = 0; i < n; ++i) {
      cloud.points[i] = Eigen::Vector3f(static_cast<float>(value_of(i, m.xyz[0])),
                                        static_cast<float>(value_of(i, m.xyz[1])),
                                        static_cast<float>(value_of(i, m.xyz[2])));
      if (normals) {
        cloud.normals[i] = Eigen::Vector3f(static_cast<float>(value_of(i, m.normal[0])),
                                           static_cast<float>(value_of(i, m.normal[1])),
                                           static_cast<float>(value_of(i, m.normal[2])));
      }
      if (colours) cloud.colors[i] = UnpackRgb(rgb_bits_of(i));
    }
  };

  const std::size_t available = bytes.size() - header.body_offset;
  switch (header.data) {
    case PcdData::kAscii: {
      cloud_io::AsciiTokens tokens(bytes, header.body_offset);
      if (n > available / 2 + 1)
        throw InputError("data is truncated: " + std::to_string(n) + " points declared");
      const std::size_t stride = header.fields.size();
      std::vector<double> table(n * stride);  // the first value of each field of each point
      std::vector<std::uint32_t> rgb(colours ? n : 0);
      for (std::size_t i = 0; i < n; ++i) {
        for (std::size_t f = 0; f < stride; ++f) {
          for (std::size_t c = 0; c < header.fields[f].count; ++c) {
            const std::string_view word = tokens.Next();
            double value;
            if (word.empty())
              throw InputError("file ends at point " + std::to_string(i) + " of " +
                               std::to_string(n) + " (truncated?)");
            if (!cloud_io::ParseNumber(word, &value)) {
              throw InputError("point " + std::to_string(i) + ", field " + header.fields[f].name +
                               ": '" + std::string(word) + "' is not a number");
            }
            if (c != 0) continue;
            table[i * stride + f] = value;
            if (static_cast<int>(f) == m.rgb) {
              // ascii rgb is the packed float's value (PCL) or the packed integer (rgba).
              if (header.fields[f].type == 'F') {
                const float as_float = static_cast<float>(value);
                std::memcpy(&rgb[i], &as_float, 4);
              } else {
                rgb[i] = static_cast<std::uint32_t>(value);
              }
            }
          }
        }
      }
      build([&](std::size_t i, int f) { return table[i * stride + f]; },
            [&](std::size_t i) { return rgb[i]; });
      break;
    }
    case PcdData::kBinary: {
      if (header.record_size > 0 && available / header.record_size < n) {
        throw InputError("binary data is truncated: " + std::to_string(n) + " points x " +
                         std::to_string(header.record_size) + " bytes declared, " +
                         std::to_string(available) + " present");
      }
      const char* base = bytes.data() + header.body_offset;
      build(
          [&](std::size_t i, int f) {
            const PcdField& field = header.fields[f];
            return cloud_io::LoadScalar(base + i * header.record_size + field.offset, field.scalar,
                                        false);
          },
          [&](std::size_t i) {
            return RgbBits(base + i * header.record_size + header.fields[m.rgb].offset);
          });
      break;
    }
    case PcdData::kCompressed: {
      if (available < 8) throw InputError("binary_compressed data is truncated (no sizes)");
      std::uint32_t compressed_size, size;
      std::memcpy(&compressed_size, bytes.data() + header.body_offset, 4);
      std::memcpy(&size, bytes.data() + header.body_offset + 4, 4);
      if (compressed_size > available - 8) throw InputError("binary_compressed data is truncated");
      std::size_t expected = 0;
      if (!cloud_io::MultiplyCounts(n, header.record_size, &expected) || size != expected) {
        throw InputError("binary_compressed: uncompressed size " + std::to_string(size) +
                         " does not match " + std::to_string(n) + " points x " +
                         std::to_string(header.record_size) + " bytes");
      }
      const std::string raw =
          LzfDecompress(bytes.substr(header.body_offset + 8, compressed_size), size);
      // Field-major: all values of field 0, then all of field 1, ...
      std::vector<std::size_t> field_start;
      std::size_t offset = 0;
      for (const PcdField& f : header.fields) {
        field_start.push_back(offset);
        offset += n * f.size * f.count;
      }
      build(
          [&](std::size_t i, int f) {
            const PcdField& field = header.fields[f];
            return cloud_io::LoadScalar(raw.data() + field_start[f] + i * field.size * field.count,
                                        field.scalar, false);
          },
          [&](std::size_t i) {
            return RgbBits(raw.data() + field_start[m.rgb] + i * 4 * header.fields[m.rgb].count);
          });
      break;
    }
  }
  return cloud;
}

}  // namespace

PointCloud ParsePcd(const std::string& bytes, const std::string& source) {
  try {
    return ParseBody(bytes, ParseHeader(bytes));
  } catch (const InputError& e) {
    throw InputError(source + ": " + e.what());
  }
}

PointCloud ReadPcd(const std::filesystem::path& path) {
  return ParsePcd(cloud_io::ReadWholeFile(path.string()), path.string());
}

std::string FormatPcd(const PointCloud& cloud, PcdFormat format) {
  cloud.Validate();
  std::ostringstream out;
  std::string fields = "x y z", sizes = "4 4 4", types = "F F F", counts = "1 1 1";
  if (cloud.has_normals()) {
    fields += " normal_x normal_y normal_z";
    sizes += " 4 4 4";
    types += " F F F";
    counts += " 1 1 1";
  }
  if (cloud.has_colors()) {
    fields += " rgb";
    sizes += " 4";
    types += " F";
    counts += " 1";
  }
  out << "# .PCD v0.7 - Point Cloud Data file format (written by keepout)\nVERSION 0.7\n"
      << "FIELDS " << fields << "\nSIZE " << sizes << "\nTYPE " << types << "\nCOUNT " << counts
      << "\n"
      << "WIDTH " << cloud.width << "\nHEIGHT " << cloud.height << "\nVIEWPOINT 0 0 0 1 0 0 0\n"
      << "POINTS " << cloud.size() << "\nDATA "
      << (format == PcdFormat::kAscii ? "ascii" : "binary") << "\n";
  for (std::size_t i = 0; i < cloud.size(); ++i) {
    float rgb = 0;
    if (cloud.has_colors()) {
      const auto& c = cloud.colors[i];
      const std::uint32_t bits = (std::uint32_t(c[0]) << 16) | (std::uint32_t(c[1]) << 8) | c[2];
      std::memcpy(&rgb, &bits, 4);
    }
    if (format == PcdFormat::kAscii) {
      const auto& p = cloud.points[i];
      out << cloud_io::FloatText(p.x()) << ' ' << cloud_io::FloatText(p.y()) << ' '
          << cloud_io::FloatText(p.z());
      if (cloud.has_normals()) {
        const auto& nrm = cloud.normals[i];
        out << ' ' << cloud_io::FloatText(nrm.x()) << ' ' << cloud_io::FloatText(nrm.y()) << ' '
            << cloud_io::FloatText(nrm.z());
      }
      if (cloud.has_colors()) out << ' ' << cloud_io::FloatText(rgb);
      out << '\n';
    } else {
      static_assert(std::endian::native == std::endian::little, "binary PCD is little endian");
      out.write(reinterpret_cast<const char*>(cloud.points[i].data()), 12);
      if (cloud.has_normals())
        out.write(reinterpret_cast<const char*>(cloud.normals[i].data()), 12);
      if (cloud.has_colors()) out.write(reinterpret_cast<const char*>(&rgb), 4);
    }
  }
  return out.str();
}

void WritePcd(const std::filesystem::path& path, const PointCloud& cloud, PcdFormat format) {
  const std::string bytes = FormatPcd(cloud, format);
  WriteFileAtomically(path, bytes);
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
