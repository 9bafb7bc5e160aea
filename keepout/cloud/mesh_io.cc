#include "keepout/cloud/mesh_io.h"

#include <algorithm>
#include <bit>
#include <cctype>
#include <cmath>
#include <cstring>
#include <sstream>
#include <string>
#include <unordered_map>

#include <Eigen/Geometry>

#include "keepout/cloud/cloud_io_internal.h"
#include "keepout/cloud/triangle_mesh.h"
#include "keepout/common/atomic_file.h"
#include "keepout/common/read_limits.h"
#include "keepout/common/error.h"

namespace keepout {
namespace {

constexpr std::uint32_t kNoNormal = 0xffffffffu;

std::string Lower(std::string s) {
  std::transform(s.begin(), s.end(), s.begin(),
                 [](unsigned char c) { return static_cast<char>(std::tolower(c)); });
  return s;
}

// One OBJ index ("7", "7/2", "7//3", "-1"), 1-based or negative (relative to the end).
std::uint32_t ObjIndex(const std::string& token, std::size_t count, int line) {
  const std::string head = token.substr(0, token.find('/'));
  char* end = nullptr;
  const long index = std::strtol(head.c_str(), &end, 10);
  if (head.empty() || *end != '\0' || index == 0) {
    throw InputError("line " + std::to_string(line) + ": bad vertex index '" + token + "'");
  }
  const long resolved = index > 0 ? index - 1 : static_cast<long>(count) + index;
  if (resolved < 0 || resolved >= static_cast<long>(count)) {
    throw InputError("line " + std::to_string(line) + ": vertex " + head + " of " +
                     std::to_string(count));
  }
  return static_cast<std::uint32_t>(resolved);
}

float Float(const std::string& token, int line) {
  char* end = nullptr;
  const float v = std::strtof(token.c_str(), &end);
  if (token.empty() || *end != '\0' || !std::isfinite(v)) {
    throw InputError("line " + std::to_string(line) + ": '" + token + "' is not a finite number");
  }
  return v;
}

struct Key {
  float x, y, z;
  bool operator==(const Key& o) const { return x == o.x && y == o.y && z == o.z; }
};
struct KeyHash {
  std::size_t operator()(const Key& k) const {
    return std::hash<float>()(k.x) * 73856093u ^ std::hash<float>()(k.y) * 19349663u ^
           std::hash<float>()(k.z) * 83492791u;
  }
};

// STL stores corners per triangle; shared corners become shared vertices.
class VertexMerger {
 public:
  explicit VertexMerger(TriangleMesh* mesh) : mesh_(mesh) {}
  std::uint32_t Add(const Eigen::Vector3f& p) {
    const Key key{p.x() + 0.0f, p.y() + 0.0f, p.z() + 0.0f};  // -0 and 0 are one corner
    const auto [it, inserted] =
        index_.try_emplace(key, static_cast<std::uint32_t>(mesh_->vertices.size()));
    if (inserted) mesh_->vertices.push_back(p);
    return it->second;
  }

 private:
  TriangleMesh* mesh_;
  std::unordered_map<Key, std::uint32_t, KeyHash> index_;
};

TriangleMesh ParseStlAscii(const std::string& text) {
  TriangleMesh mesh;
  VertexMerger merger(&mesh);
  std::istringstream in(text);
  std::string line;
  int number = 0;
  std::vector<std::uint32_t> corners;
  while (std::getline(in, line)) {
    ++number;
    std::istringstream words(line);
    std::string word;
    words >> word;
    word = Lower(word);
    if (word == "vertex") {
      std::string x, y, z;
      words >> x >> y >> z;
      corners.push_back(merger.Add({Float(x, number), Float(y, number), Float(z, number)}));
    } else if (word == "endloop") {
      if (corners.size() != 3) {
        throw InputError("line " + std::to_string(number) + ": a facet needs 3 vertices, got " +
                         std::to_string(corners.size()));
      }
      mesh.triangles.push_back({corners[0], corners[1], corners[2]});
      corners.clear();
    }
  }
  if (mesh.triangles.empty()) throw InputError("no facets");
  return mesh;
}

float ReadLeFloat(const char* p) {
  std::uint32_t bits;
  std::memcpy(&bits, p, 4);
  if constexpr (std::endian::native == std::endian::big) bits = __builtin_bswap32(bits);
  float v;
  std::memcpy(&v, &bits, 4);
  return v;
}

void AppendLe(std::string* out, const void* value, std::size_t bytes) {
  const char* p = static_cast<const char*>(value);
  if constexpr (std::endian::native == std::endian::little) {
    out->append(p, bytes);
  } else {
    for (std::size_t i = bytes; i > 0; --i) out->push_back(p[i - 1]);
  }
}

// Reads the header line by line from `pos`, skipping blank lines.
std::string VtkLine(const std::string& bytes, std::size_t* pos) {
  while (*pos < bytes.size()) {
    const std::size_t end = std::min(bytes.find('\n', *pos), bytes.size());
    std::string line = bytes.substr(*pos, end - *pos);
    *pos = end + 1;
    while (!line.empty() && (line.back() == '\r' || line.back() == ' ')) line.pop_back();
    if (!line.empty()) return line;
  }
  throw InputError("ends early");
}

// Values of a legacy VTK data block: ASCII tokens, or big-endian binary of `type`.
class VtkReader {
 public:
  VtkReader(const std::string& bytes, bool binary) : bytes_(bytes), binary_(binary) {}
  std::size_t pos = 0;

  double Next(const std::string& type) {
    if (!binary_) {
      while (pos < bytes_.size() && std::isspace(static_cast<unsigned char>(bytes_[pos]))) ++pos;
      const std::size_t start = pos;
      while (pos < bytes_.size() && !std::isspace(static_cast<unsigned char>(bytes_[pos]))) ++pos;
      if (start == pos) throw InputError("ends inside a data block");
      const std::string token = bytes_.substr(start, pos - start);
      char* end = nullptr;
      const double v = std::strtod(token.c_str(), &end);
      if (*end != '\0') throw InputError("'" + token + "' is not a number");
      return v;
    }
    const std::size_t size = type == "double" || type == "vtktypeint64" || type == "long" ? 8 : 4;
    if (pos + size > bytes_.size()) throw InputError("ends inside a binary block");
    unsigned char b[8];
    for (std::size_t i = 0; i < size; ++i)
      b[i] = static_cast<unsigned char>(bytes_[pos + size - 1 - i]);
    pos += size;
    if (type == "float") {
      float f;
      std::memcpy(&f, b, 4);
      return f;
    }
    if (type == "double") {
      double d;
      std::memcpy(&d, b, 8);
      return d;
    }
    if (size == 8) {
      std::int64_t i;
      std::memcpy(&i, b, 8);
      return static_cast<double>(i);
    }
    std::int32_t i;
    std::memcpy(&i, b, 4);
    return i;
  }
  // After a binary block, the next header starts on a new line.
  void EndBlock() {
    if (binary_ && pos < bytes_.size() && bytes_[pos] == '\n') ++pos;
  }

 private:
  const std::string& bytes_;
  bool binary_;
};

std::size_t VtkCount(const std::string& token, const std::string& what) {
  char* end = nullptr;
  const long long n = std::strtoll(token.c_str(), &end, 10);
  if (token.empty() || *end != '\0' || n < 0 || n > (1ll << 31)) {
    throw InputError("bad " + what + " count '" + token + "' (must be a whole number from 0 to " +
                     std::to_string(1ll << 31) + ")");
  }
  return static_cast<std::size_t>(n);
}

// A value read as an index or offset: a whole number in [0, most], checked before it is
// converted (a negative, NaN or too-large id must not become some other vertex).
std::size_t VtkIndex(double v, double most, const std::string& what) {
  if (!(v >= 0 && v <= most) || v != std::floor(v)) {
    throw InputError("bad " + what + " " + std::to_string(v) + " (must be a whole number in [0, " +
                     std::to_string(static_cast<std::size_t>(most)) + "])");
  }
  return static_cast<std::size_t>(v);
}

// A count of values in a block: each takes at least 2 bytes in ascii (a digit and a space) and
// 4 in binary, so one the rest of the file cannot hold is an error before anything is sized
// from it.
void VtkCountFits(std::size_t count, std::size_t left, bool binary, const std::string& what) {
  const std::size_t most = binary ? left / 4 : (left + 1) / 2;  // the last needs no space
  if (count > most) {
    throw InputError(what + " declares " + std::to_string(count) + " values, more than the " +
                     std::to_string(left) + " bytes left can hold (truncated?)");
  }
}

// One legacy-VTK cell of a section: a polygon becomes a fan, a strip alternates its winding;
// lines and vertices hold no surface.
void AddCell(const std::string& section, const std::vector<std::uint32_t>& cell,
             TriangleMesh* mesh) {
  if (section != "POLYGONS" && section != "TRIANGLE_STRIPS") return;
  for (const std::uint32_t v : cell) {
    if (v >= mesh->vertices.size()) {
      throw InputError("a cell uses point " + std::to_string(v) + " of " +
                       std::to_string(mesh->vertices.size()));
    }
  }
  for (std::size_t k = 2; k < cell.size(); ++k) {
    if (section == "POLYGONS") {
      mesh->triangles.push_back({cell[0], cell[k - 1], cell[k]});
    } else if (k % 2 == 0) {
      mesh->triangles.push_back({cell[k - 2], cell[k - 1], cell[k]});
    } else {
      mesh->triangles.push_back({cell[k - 1], cell[k - 2], cell[k]});
    }
  }
}

}  // namespace

TriangleMesh ParseObj(const std::string& text, const std::string& source) {
  try {
    TriangleMesh mesh;
    std::vector<Eigen::Vector3f> vn;
    std::vector<std::uint32_t> normal_of;  // per vertex, from the faces' v//vn references
    std::istringstream in(text);
    std::string line;
    int number = 0;
    bool any_normals = false;
    while (std::getline(in, line)) {
      ++number;
      std::istringstream words(line);
      std::string tag;
      if (!(words >> tag) || tag[0] == '#') continue;
      if (tag == "v" || tag == "vn") {
        std::string x, y, z;
        if (!(words >> x >> y >> z)) {
          throw InputError("line " + std::to_string(number) + ": '" + tag + "' needs x y z");
        }
        const Eigen::Vector3f p(Float(x, number), Float(y, number), Float(z, number));
        (tag == "v" ? mesh.vertices : vn).push_back(p);
        if (mesh.vertices.size() > GetReadLimits().max_points) {
          CheckPointCount(mesh.vertices.size(), "line " + std::to_string(number) + ": the file");
        }
      } else if (tag == "f") {
        std::vector<std::uint32_t> corners;
        for (std::string token; words >> token;) {
          corners.push_back(ObjIndex(token, mesh.vertices.size(), number));
          const std::size_t slash = token.rfind('/');
          if (slash != std::string::npos && slash + 1 < token.size() && token.find('/') != slash) {
            normal_of.resize(mesh.vertices.size(), kNoNormal);
            normal_of[corners.back()] = ObjIndex(token.substr(slash + 1), vn.size(), number);
            any_normals = true;
          }
        }
        if (corners.size() < 3) {
          throw InputError("line " + std::to_string(number) + ": a face needs 3 or more vertices");
        }
        for (std::size_t k = 1; k + 1 < corners.size(); ++k)
          mesh.triangles.push_back({corners[0], corners[k], corners[k + 1]});
        if (mesh.triangles.size() > GetReadLimits().max_faces) {
          CheckFaceCount(mesh.triangles.size(), "line " + std::to_string(number) + ": the file");
        }
      }
    }
    if (mesh.vertices.empty()) throw InputError("no vertices");
    if (any_normals) {
      normal_of.resize(mesh.vertices.size(), kNoNormal);
      mesh.normals.assign(mesh.vertices.size(), Eigen::Vector3f::Constant(NAN));
      for (std::size_t i = 0; i < mesh.vertices.size(); ++i) {
        if (normal_of[i] != kNoNormal) mesh.normals[i] = vn[normal_of[i]];
      }
    }
    mesh.Validate();
    return mesh;
  } catch (const InputError& e) {
    throw InputError(source + ": " + e.what());
  }
}

TriangleMesh ParseStl(const std::string& bytes, const std::string& source) {
  try {
    // Binary: an 80-byte header, a count, 50 bytes a triangle. Some binary files start with
    // "solid" too, so the size decides.
    if (bytes.size() >= 84) {
      std::uint32_t count;
      std::memcpy(&count, bytes.data() + 80, 4);
      if constexpr (std::endian::native == std::endian::big) count = __builtin_bswap32(count);
      if (bytes.size() == 84 + 50ull * count) {
        CheckFaceCount(count, "the binary STL header");
        TriangleMesh mesh;
        VertexMerger merger(&mesh);
        for (std::uint32_t t = 0; t < count; ++t) {
          const char* p = bytes.data() + 84 + 50ull * t + 12;  // past the facet normal
          std::array<std::uint32_t, 3> tri;
          for (std::size_t k = 0; k < 3; ++k) {
            const Eigen::Vector3f v(ReadLeFloat(p + 12 * k), ReadLeFloat(p + 12 * k + 4),
                                    ReadLeFloat(p + 12 * k + 8));
            if (!v.allFinite()) {
              throw InputError("triangle " + std::to_string(t) + " has a non-finite corner");
            }
            tri[k] = merger.Add(v);
          }
          mesh.triangles.push_back(tri);
        }
        return mesh;
      }
    }
    if (Lower(bytes.substr(0, 5)) == "solid") return ParseStlAscii(bytes);
    throw InputError("neither ascii STL (\"solid ...\") nor binary STL (84 + 50 x count bytes)");
  } catch (const InputError& e) {
    throw InputError(source + ": " + e.what());
  }
}

TriangleMesh ParseLegacyVtk(const std::string& bytes, const std::string& source) {
  try {
    std::size_t pos = 0;
    if (VtkLine(bytes, &pos).rfind("# vtk DataFile", 0) != 0) {
      throw InputError("not a legacy VTK file (no '# vtk DataFile' line)");
    }
    VtkLine(bytes, &pos);  // title
    const std::string encoding = Lower(VtkLine(bytes, &pos));
    if (encoding != "ascii" && encoding != "binary") {
      throw InputError("expected ASCII or BINARY, got '" + encoding + "'");
    }
    const std::string dataset = VtkLine(bytes, &pos);
    if (dataset != "DATASET POLYDATA") {
      throw InputError("only DATASET POLYDATA is a surface mesh, got '" + dataset + "'");
    }
    VtkReader reader(bytes, encoding == "binary");
    reader.pos = pos;
    TriangleMesh mesh;
    bool have_points = false;
    while (true) {
      std::size_t line_pos = reader.pos;
      while (line_pos < bytes.size() && std::isspace(static_cast<unsigned char>(bytes[line_pos])))
        ++line_pos;
      if (line_pos >= bytes.size()) break;
      std::size_t p = line_pos;
      std::istringstream header(VtkLine(bytes, &p));
      reader.pos = p;
      std::string keyword, a, b;
      header >> keyword >> a >> b;
      if (keyword == "METADATA") {  // information keys, up to a blank line
        const std::size_t blank = bytes.find("\n\n", p - 1);
        reader.pos = blank == std::string::npos ? bytes.size() : blank + 2;
        continue;
      }
      if (keyword == "POINT_DATA" || keyword == "CELL_DATA" || keyword == "FIELD") {
        break;  // attributes: not geometry
      }
      if (keyword == "POINTS") {
        const std::size_t n = VtkCount(a, "POINTS");
        CheckPointCount(n, "POINTS");
        if (b != "float" && b != "double") throw InputError("POINTS of type '" + b + "'");
        VtkCountFits(3 * n, bytes.size() - reader.pos, encoding == "binary", "POINTS");
        mesh.vertices.resize(n);
        for (std::size_t i = 0; i < n; ++i) {
          for (int k = 0; k < 3; ++k) {
            const double v = reader.Next(b);
            if (!std::isfinite(v))
              throw InputError("point " + std::to_string(i) + " is not finite");
            mesh.vertices[i][k] = static_cast<float>(v);
          }
        }
        reader.EndBlock();
        have_points = true;
      } else if (keyword == "POLYGONS" || keyword == "TRIANGLE_STRIPS" || keyword == "LINES" ||
                 keyword == "VERTICES") {
        if (!have_points) throw InputError(keyword + " before POINTS");
        const std::size_t cells = VtkCount(a, keyword);
        if (keyword == "POLYGONS" || keyword == "TRIANGLE_STRIPS") CheckFaceCount(cells, keyword);
        const std::size_t size = VtkCount(b, keyword + " size");
        // VTK 5.1 writes OFFSETS (`cells` of them: one more than the cells) and CONNECTIVITY
        // (`size` ids) arrays; older files a count before each cell.
        // (A header line that ends the file without a newline leaves pos one past the end.)
        std::size_t peek = std::min(reader.pos, bytes.size());
        while (peek < bytes.size() && std::isspace(static_cast<unsigned char>(bytes[peek]))) ++peek;
        if (bytes.compare(peek, 7, "OFFSETS") == 0) {
          std::size_t q = peek;
          std::istringstream offsets_header(VtkLine(bytes, &q));
          std::string word, type;
          offsets_header >> word >> type;
          reader.pos = q;
          VtkCountFits(cells, bytes.size() - reader.pos, encoding == "binary", "OFFSETS");
          std::vector<std::size_t> offsets(cells);
          for (auto& o : offsets) o = VtkIndex(reader.Next(type), static_cast<double>(size), "offset");
          reader.EndBlock();
          std::istringstream connectivity_header(VtkLine(bytes, &reader.pos));
          connectivity_header >> word >> type;
          if (word != "CONNECTIVITY") throw InputError("OFFSETS without CONNECTIVITY");
          VtkCountFits(size, bytes.size() - reader.pos, encoding == "binary", "CONNECTIVITY");
          std::vector<std::uint32_t> ids(size);
          for (auto& id : ids)
            id = static_cast<std::uint32_t>(VtkIndex(reader.Next(type), 4294967295.0, "point id"));
          reader.EndBlock();
          for (std::size_t c = 0; c + 1 < cells; ++c) {
            if (offsets[c] > offsets[c + 1] || offsets[c + 1] > size)
              throw InputError("bad OFFSETS");
            const std::vector<std::uint32_t> cell(ids.begin() + static_cast<long>(offsets[c]),
                                                  ids.begin() + static_cast<long>(offsets[c + 1]));
            AddCell(keyword, cell, &mesh);
          }
          continue;
        }
        std::size_t read = 0;
        std::vector<std::uint32_t> cell;
        for (std::size_t c = 0; c < cells; ++c) {
          const std::size_t count = VtkIndex(reader.Next("int"), static_cast<double>(size),
                                             keyword + " cell " + std::to_string(c) + " size");
          if (read + 1 + count > size) {
            throw InputError(keyword + " cell " + std::to_string(c) + " overruns the block");
          }
          cell.resize(count);
          for (auto& v : cell) {
            v = static_cast<std::uint32_t>(VtkIndex(reader.Next("int"), 4294967295.0,
                                                    keyword + " cell " + std::to_string(c) + " index"));
          }
          read += 1 + cell.size();
          AddCell(keyword, cell, &mesh);
        }
        reader.EndBlock();
      } else {
        throw InputError("unexpected section '" + keyword + "'");
      }
    }
    if (!have_points) throw InputError("no POINTS");
    return mesh;
  } catch (const InputError& e) {
    throw InputError(source + ": " + e.what());
  }
}

TriangleMesh ReadMesh(const std::filesystem::path& path) {
  const std::string ext = Lower(path.extension().string());
  if (ext == ".ply") return ReadPlyMesh(path);
  if (ext == ".obj") return ParseObj(cloud_io::ReadWholeFile(path.string()), path.string());
  if (ext == ".stl") return ParseStl(cloud_io::ReadWholeFile(path.string()), path.string());
  if (ext == ".vtk") return ParseLegacyVtk(cloud_io::ReadWholeFile(path.string()), path.string());
  throw InputError(path.string() + ": expected a .ply, .obj, .stl or .vtk mesh");
}

std::string FormatPlyMesh(const TriangleMesh& mesh) {
  mesh.Validate();
  std::string out = "ply\nformat binary_little_endian 1.0\ncomment written by keepout\n";
  out += "element vertex " + std::to_string(mesh.vertices.size()) + "\n";
  out += "property float x\nproperty float y\nproperty float z\n";
  if (!mesh.normals.empty()) out += "property float nx\nproperty float ny\nproperty float nz\n";
  out += "element face " + std::to_string(mesh.triangles.size()) + "\n";
  out += "property list uchar uint vertex_indices\nend_header\n";
  for (std::size_t i = 0; i < mesh.vertices.size(); ++i) {
    AppendLe(&out, mesh.vertices[i].data(), 4);
    AppendLe(&out, mesh.vertices[i].data() + 1, 4);
    AppendLe(&out, mesh.vertices[i].data() + 2, 4);
    if (!mesh.normals.empty()) {
      for (int k = 0; k < 3; ++k) AppendLe(&out, mesh.normals[i].data() + k, 4);
    }
  }
  for (const auto& t : mesh.triangles) {
    out.push_back(3);
    for (const std::uint32_t v : t) AppendLe(&out, &v, 4);
  }
  return out;
}

std::string FormatObj(const TriangleMesh& mesh) {
  mesh.Validate();
  std::string out = "# written by keepout\n";
  char line[128];
  for (const auto& v : mesh.vertices) {
    std::snprintf(line, sizeof line, "v %.9g %.9g %.9g\n", v.x(), v.y(), v.z());
    out += line;
  }
  for (const auto& n : mesh.normals) {
    std::snprintf(line, sizeof line, "vn %.9g %.9g %.9g\n", n.x(), n.y(), n.z());
    out += line;
  }
  for (const auto& t : mesh.triangles) {
    if (mesh.normals.empty()) {
      std::snprintf(line, sizeof line, "f %u %u %u\n", t[0] + 1, t[1] + 1, t[2] + 1);
    } else {
      std::snprintf(line, sizeof line, "f %u//%u %u//%u %u//%u\n", t[0] + 1, t[0] + 1, t[1] + 1,
                    t[1] + 1, t[2] + 1, t[2] + 1);
    }
    out += line;
  }
  return out;
}

std::string FormatStl(const TriangleMesh& mesh) {
  mesh.Validate();
  std::string out(80, '\0');
  std::memcpy(out.data(), "binary STL written by keepout", 29);
  const auto count = static_cast<std::uint32_t>(mesh.triangles.size());
  AppendLe(&out, &count, 4);
  for (const auto& t : mesh.triangles) {
    const Eigen::Vector3f& a = mesh.vertices[t[0]];
    const Eigen::Vector3f& b = mesh.vertices[t[1]];
    const Eigen::Vector3f& c = mesh.vertices[t[2]];
    Eigen::Vector3f n = (b - a).cross(c - a);
    n = n.norm() > 0 ? Eigen::Vector3f(n.normalized()) : Eigen::Vector3f::Zero();
    const Eigen::Vector3f* corners[] = {&n, &a, &b, &c};
    for (const Eigen::Vector3f* v : corners) {
      for (int k = 0; k < 3; ++k) AppendLe(&out, v->data() + k, 4);
    }
    const std::uint16_t attributes = 0;
    AppendLe(&out, &attributes, 2);
  }
  return out;
}

void WriteMesh(const std::filesystem::path& path, const TriangleMesh& mesh) {
  const std::string ext = Lower(path.extension().string());
  std::string bytes;
  if (ext == ".ply") {
    bytes = FormatPlyMesh(mesh);
  } else if (ext == ".obj") {
    bytes = FormatObj(mesh);
  } else if (ext == ".stl") {
    bytes = FormatStl(mesh);
  } else {
    throw InputError(path.string() + ": expected a .ply, .obj or .stl mesh");
  }
  WriteFileAtomically(path, bytes);
}

}  // namespace keepout
