#include <cmath>
#include <cstdio>
#include <optional>
#include <sstream>

#include <Eigen/Geometry>

#include "keepout/cloud/ply_io.h"
#include "keepout/cloud/cloud_io_internal.h"
#include "keepout/common/atomic_file.h"
#include "keepout/common/read_limits.h"

namespace keepout {
namespace {

using cloud_io::Scalar;

std::optional<Scalar> PlyScalar(std::string_view name) {
  if (name == "char" || name == "int8") return Scalar::kI8;
  if (name == "uchar" || name == "uint8") return Scalar::kU8;
  if (name == "short" || name == "int16") return Scalar::kI16;
  if (name == "ushort" || name == "uint16") return Scalar::kU16;
  if (name == "int" || name == "int32") return Scalar::kI32;
  if (name == "uint" || name == "uint32") return Scalar::kU32;
  if (name == "float" || name == "float32") return Scalar::kF32;
  if (name == "double" || name == "float64") return Scalar::kF64;
  return std::nullopt;
}

struct PlyProperty {
  std::string name;
  Scalar type = Scalar::kF32;
  bool is_list = false;
  Scalar count_type = Scalar::kU8;
};

struct PlyElement {
  std::string name;
  std::size_t count = 0;
  std::vector<PlyProperty> properties;
};

enum class Encoding { kAscii, kLittle, kBig };

struct PlyHeader {
  Encoding encoding = Encoding::kAscii;
  std::vector<PlyElement> elements;
  std::size_t body_offset = 0;
  std::size_t organized_width = 0, organized_height = 0;
};

PlyHeader ParseHeader(const std::string& bytes) {
  PlyHeader header;
  std::size_t pos = 0;
  bool have_format = false;
  int line_number = 0;
  while (true) {
    const std::size_t end = bytes.find('\n', pos);
    if (end == std::string::npos) throw InputError("header has no end_header line");
    const std::string_view line = std::string_view(bytes).substr(pos, end - pos);
    pos = end + 1;
    ++line_number;
    const auto words = cloud_io::Words(line);
    if (line_number == 1) {
      if (words.size() != 1 || words[0] != "ply")
        throw InputError("not a PLY file (no 'ply' magic line)");
      continue;
    }
    if (words.empty()) continue;
    const std::string where = "header line " + std::to_string(line_number) + ": ";
    if (words[0] == "format") {
      if (words.size() < 2) throw InputError(where + "format needs a type");
      if (words[1] == "ascii")
        header.encoding = Encoding::kAscii;
      else if (words[1] == "binary_little_endian")
        header.encoding = Encoding::kLittle;
      else if (words[1] == "binary_big_endian")
        header.encoding = Encoding::kBig;
      else
        throw InputError(where + "unknown format '" + std::string(words[1]) + "'");
      have_format = true;
    } else if (words[0] == "comment") {
      std::size_t w = 0, h = 0;
      if (words.size() == 5 && words[1] == "keepout" && words[2] == "organized" &&
          cloud_io::ParseCount(words[3], &w) && cloud_io::ParseCount(words[4], &h)) {
        header.organized_width = w;
        header.organized_height = h;
      }
    } else if (words[0] == "obj_info") {
    } else if (words[0] == "element") {
      PlyElement element;
      if (words.size() != 3 || !cloud_io::ParseCount(words[2], &element.count)) {
        throw InputError(where + "expected 'element NAME COUNT'");
      }
      element.name = std::string(words[1]);
      header.elements.push_back(std::move(element));
    } else if (words[0] == "property") {
      if (header.elements.empty()) throw InputError(where + "property before any element");
      PlyProperty property;
      if (words.size() == 5 && words[1] == "list") {
        const auto count_type = PlyScalar(words[2]), item_type = PlyScalar(words[3]);
        if (!count_type || !item_type || cloud_io::IsFloat(*count_type)) {
          throw InputError(where + "bad list property types");
        }
        property.is_list = true;
        property.count_type = *count_type;
        property.type = *item_type;
        property.name = std::string(words[4]);
      } else if (words.size() == 3) {
        const auto type = PlyScalar(words[1]);
        if (!type)
          throw InputError(where + "unknown property type '" + std::string(words[1]) + "'");
        property.type = *type;
        property.name = std::string(words[2]);
      } else {
        throw InputError(where + "expected 'property TYPE NAME' or 'property list T T NAME'");
      }
      header.elements.back().properties.push_back(std::move(property));
    } else if (words[0] == "end_header") {
      break;
    } else {
      throw InputError(where + "unexpected '" + std::string(words[0]) + "'");
    }
  }
  if (!have_format) throw InputError("header has no format line");
  header.body_offset = pos;
  return header;
}

// Where the vertex's properties land in the cloud.
struct VertexFields {
  int xyz[3] = {-1, -1, -1};
  int normal[3] = {-1, -1, -1};
  int colour[3] = {-1, -1, -1};
};

VertexFields MapVertexFields(const PlyElement& vertex) {
  VertexFields f;
  for (int i = 0; i < static_cast<int>(vertex.properties.size()); ++i) {
    const PlyProperty& p = vertex.properties[i];
    if (p.is_list) continue;
    const std::string& n = p.name;
    if (n == "x")
      f.xyz[0] = i;
    else if (n == "y")
      f.xyz[1] = i;
    else if (n == "z")
      f.xyz[2] = i;
    else if (n == "nx" || n == "normal_x")
      f.normal[0] = i;
    else if (n == "ny" || n == "normal_y")
      f.normal[1] = i;
    else if (n == "nz" || n == "normal_z")
      f.normal[2] = i;
    else if (n == "red" || n == "r" || n == "diffuse_red")
      f.colour[0] = i;
    else if (n == "green" || n == "g" || n == "diffuse_green")
      f.colour[1] = i;
    else if (n == "blue" || n == "b" || n == "diffuse_blue")
      f.colour[2] = i;
  }
  if (f.xyz[0] < 0 || f.xyz[1] < 0 || f.xyz[2] < 0) {
    throw InputError("vertex element has no x, y and z properties");
  }
  return f;
}

bool AllSet(const int (&fields)[3]) { return fields[0] >= 0 && fields[1] >= 0 && fields[2] >= 0; }

void StoreVertex(const std::vector<double>& values, const PlyElement& vertex, const VertexFields& f,
                 bool normals, bool colours, PointCloud* cloud) {
  cloud->points.emplace_back(static_cast<float>(values[f.xyz[0]]),
                             static_cast<float>(values[f.xyz[1]]),
                             static_cast<float>(values[f.xyz[2]]));
  if (normals) {
    cloud->normals.emplace_back(static_cast<float>(values[f.normal[0]]),
                                static_cast<float>(values[f.normal[1]]),
                                static_cast<float>(values[f.normal[2]]));
  }
  if (colours) {
    cloud->colors.push_back(
        {cloud_io::ColourByte(values[f.colour[0]], vertex.properties[f.colour[0]].type),
         cloud_io::ColourByte(values[f.colour[1]], vertex.properties[f.colour[1]].type),
         cloud_io::ColourByte(values[f.colour[2]], vertex.properties[f.colour[2]].type)});
  }
}

bool IsFaceIndexList(const PlyElement& element, const PlyProperty& property) {
  return element.name == "face" && property.is_list &&
         (property.name == "vertex_indices" || property.name == "vertex_index");
}

// Splits a polygon into a fan of triangles.
void AddPolygon(const std::vector<double>& corners, std::size_t face,
                std::vector<std::array<std::uint32_t, 3>>* triangles) {
  if (corners.size() < 3) {
    throw InputError("face " + std::to_string(face) + " has " + std::to_string(corners.size()) +
                     " corners");
  }
  for (double c : corners) {
    if (!(c >= 0) || c != std::floor(c) || c > 4294967295.0) {
      throw InputError("face " + std::to_string(face) + ": bad vertex index");
    }
  }
  for (std::size_t k = 1; k + 1 < corners.size(); ++k) {
    triangles->push_back({static_cast<std::uint32_t>(corners[0]),
                          static_cast<std::uint32_t>(corners[k]),
                          static_cast<std::uint32_t>(corners[k + 1])});
  }
}

// Reads the vertices and, when `triangles` is given, the faces.
PointCloud ParseBody(const std::string& bytes, const PlyHeader& header,
                     std::vector<std::array<std::uint32_t, 3>>* triangles = nullptr) {
  const PlyElement* vertex = nullptr;
  for (const PlyElement& e : header.elements) {
    if (e.name == "vertex") vertex = &e;
  }
  if (!vertex) throw InputError("no vertex element");
  CheckPointCount(vertex->count, "element vertex");
  if (triangles) {
    for (const PlyElement& e : header.elements) {
      if (e.name == "face") CheckFaceCount(e.count, "element face");
    }
  }
  const VertexFields fields = MapVertexFields(*vertex);
  const bool normals = AllSet(fields.normal), colours = AllSet(fields.colour);

  PointCloud cloud;
  std::vector<double> values, corners;
  bool have_vertices = false;
  // Elements after the vertices are read only for the faces.
  auto done = [&](const PlyElement& element) {
    if (&element == vertex) have_vertices = true;
    return have_vertices && (!triangles || element.name == "face");
  };
  if (header.encoding == Encoding::kAscii) {
    cloud_io::AsciiTokens tokens(bytes, header.body_offset);
    for (const PlyElement& element : header.elements) {
      const bool is_vertex = &element == vertex;
      // An element with no properties holds no data, whatever its count (10^18 rows of nothing
      // would take forever to read).
      if (element.properties.empty()) {
        if (done(element)) break;
        continue;
      }
      if (is_vertex) cloud.points.reserve(std::min(element.count, tokens.remaining() / 2 + 1));
      for (std::size_t r = 0; r < element.count; ++r) {
        values.assign(element.properties.size(), 0.0);
        for (std::size_t k = 0; k < element.properties.size(); ++k) {
          const PlyProperty& p = element.properties[k];
          auto next = [&]() {
            const std::string_view word = tokens.Next();
            double value;
            if (word.empty()) {
              throw InputError("file ends in " + element.name + " " + std::to_string(r) + " of " +
                               std::to_string(element.count) + " (truncated?)");
            }
            if (!cloud_io::ParseNumber(word, &value)) {
              throw InputError(element.name + " " + std::to_string(r) + ", property " + p.name +
                               ": '" + std::string(word) + "' is not a number");
            }
            return value;
          };
          if (p.is_list) {
            const double n = next();
            if (!(n >= 0) || n != std::floor(n)) {
              throw InputError(element.name + " " + std::to_string(r) + ": bad list length");
            }
            // Each item is a word of the rest of the file: more than it holds is a truncation.
            if (n > static_cast<double>(tokens.remaining())) {
              throw InputError(element.name + " " + std::to_string(r) + ": a list of " +
                               std::to_string(n) + " items, more than the file holds (truncated?)");
            }
            const bool keep = triangles && IsFaceIndexList(element, p);
            corners.clear();
            for (std::size_t item = 0; item < static_cast<std::size_t>(n); ++item) {
              const double value = next();
              if (keep) corners.push_back(value);
            }
            if (keep) AddPolygon(corners, r, triangles);
          } else {
            values[k] = next();
          }
        }
        if (is_vertex) StoreVertex(values, element, fields, normals, colours, &cloud);
      }
      if (done(element)) break;  // the rest is not ours
    }
  } else {
    const bool swap =
        (header.encoding == Encoding::kBig) != (std::endian::native == std::endian::big);
    std::size_t pos = header.body_offset;
    for (const PlyElement& element : header.elements) {
      const bool is_vertex = &element == vertex;
      bool fixed = true;
      std::size_t stride = 0;  // a row's size, or without its lists' items its least size
      for (const PlyProperty& p : element.properties) {
        fixed = fixed && !p.is_list;
        stride += cloud_io::ScalarSize(p.is_list ? p.count_type : p.type);
      }
      if (element.properties.empty()) {  // no data, whatever its count
        if (done(element)) break;
        continue;
      }
      if (fixed && element.count > 0 && (bytes.size() - pos) / element.count < stride) {
        throw InputError(element.name + " data is truncated: " + std::to_string(element.count) +
                         " x " + std::to_string(stride) + " bytes declared, " +
                         std::to_string(bytes.size() - pos) + " present");
      }
      // Not more rows than the rest of the file could hold at their least size.
      if (is_vertex) cloud.points.reserve(std::min(element.count, (bytes.size() - pos) / stride));
      for (std::size_t r = 0; r < element.count; ++r) {
        values.assign(element.properties.size(), 0.0);
        for (std::size_t k = 0; k < element.properties.size(); ++k) {
          const PlyProperty& p = element.properties[k];
          auto take = [&](Scalar type) {
            const std::size_t size = cloud_io::ScalarSize(type);
            if (pos + size > bytes.size()) {
              throw InputError("file ends in " + element.name + " " + std::to_string(r) + " of " +
                               std::to_string(element.count) + " (truncated?)");
            }
            const double value = cloud_io::LoadScalar(bytes.data() + pos, type, swap);
            pos += size;
            return value;
          };
          if (p.is_list) {
            const double n = take(p.count_type);
            if (!(n >= 0))
              throw InputError(element.name + " " + std::to_string(r) + ": negative list length");
            // Compared before converting: a 64-bit count must not overflow the byte count.
            const std::size_t item_size = cloud_io::ScalarSize(p.type);
            if (n > static_cast<double>((bytes.size() - pos) / item_size)) {
              throw InputError(element.name + " list data is truncated");
            }
            const std::size_t skip = static_cast<std::size_t>(n) * item_size;
            if (triangles && IsFaceIndexList(element, p)) {
              corners.clear();
              for (std::size_t item = 0; item < static_cast<std::size_t>(n); ++item) {
                corners.push_back(take(p.type));
              }
              AddPolygon(corners, r, triangles);
            } else {
              pos += skip;
            }
          } else {
            values[k] = take(p.type);
          }
        }
        if (is_vertex) StoreVertex(values, element, fields, normals, colours, &cloud);
      }
      if (done(element)) break;
    }
  }
  const std::size_t n = cloud.points.size();
  std::size_t organized = 0;
  if (header.organized_width > 0 && header.organized_height > 1 &&
      cloud_io::MultiplyCounts(header.organized_width, header.organized_height, &organized) &&
      organized == n) {
    cloud.width = header.organized_width;
    cloud.height = header.organized_height;
  } else {
    cloud.width = n;
    cloud.height = 1;
  }
  return cloud;
}

}  // namespace

PointCloud ParsePly(const std::string& bytes, const std::string& source) {
  try {
    return ParseBody(bytes, ParseHeader(bytes));
  } catch (const InputError& e) {
    throw InputError(source + ": " + e.what());
  }
}

TriangleMesh ParsePlyMesh(const std::string& bytes, const std::string& source) {
  try {
    TriangleMesh mesh;
    PointCloud cloud = ParseBody(bytes, ParseHeader(bytes), &mesh.triangles);
    mesh.vertices = std::move(cloud.points);
    mesh.normals = std::move(cloud.normals);
    mesh.Validate();
    return mesh;
  } catch (const InputError& e) {
    throw InputError(source + ": " + e.what());
  }
}

TriangleMesh ReadPlyMesh(const std::filesystem::path& path) {
  return ParsePlyMesh(cloud_io::ReadWholeFile(path.string()), path.string());
}

PointCloud ReadPly(const std::filesystem::path& path) {
  return ParsePly(cloud_io::ReadWholeFile(path.string()), path.string());
}

std::string FormatPly(const PointCloud& cloud, PlyFormat format) {
  cloud.Validate();
  std::ostringstream out;
  out << "ply\nformat " << (format == PlyFormat::kAscii ? "ascii" : "binary_little_endian")
      << " 1.0\ncomment written by keepout\n";
  if (cloud.organized())
    out << "comment keepout organized " << cloud.width << " " << cloud.height << "\n";
  out << "element vertex " << cloud.size() << "\n";
  out << "property float x\nproperty float y\nproperty float z\n";
  if (cloud.has_normals()) out << "property float nx\nproperty float ny\nproperty float nz\n";
  if (cloud.has_colors()) out << "property uchar red\nproperty uchar green\nproperty uchar blue\n";
  out << "end_header\n";
  for (std::size_t i = 0; i < cloud.size(); ++i) {
    if (format == PlyFormat::kAscii) {
      const auto& p = cloud.points[i];
      out << cloud_io::FloatText(p.x()) << ' ' << cloud_io::FloatText(p.y()) << ' '
          << cloud_io::FloatText(p.z());
      if (cloud.has_normals()) {
        const auto& n = cloud.normals[i];
        out << ' ' << cloud_io::FloatText(n.x()) << ' ' << cloud_io::FloatText(n.y()) << ' '
            << cloud_io::FloatText(n.z());
      }
      if (cloud.has_colors()) {
        const auto& c = cloud.colors[i];
        out << ' ' << int(c[0]) << ' ' << int(c[1]) << ' ' << int(c[2]);
      }
      out << '\n';
    } else {
      static_assert(std::endian::native == std::endian::little,
                    "binary PLY writer assumes little endian");
      out.write(reinterpret_cast<const char*>(cloud.points[i].data()), 12);
      if (cloud.has_normals())
        out.write(reinterpret_cast<const char*>(cloud.normals[i].data()), 12);
      if (cloud.has_colors()) out.write(reinterpret_cast<const char*>(cloud.colors[i].data()), 3);
    }
  }
  return out.str();
}

void WritePly(const std::filesystem::path& path, const PointCloud& cloud, PlyFormat format) {
  const std::string bytes = FormatPly(cloud, format);
  WriteFileAtomically(path, bytes);
}

}  // namespace keepout
