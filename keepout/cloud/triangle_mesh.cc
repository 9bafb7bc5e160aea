#include "keepout/cloud/triangle_mesh.h"

#include <cmath>
#include <string>

#include <Eigen/Geometry>

#include "keepout/common/error.h"

namespace keepout {

void TriangleMesh::Validate() const {
  if (!normals.empty() && normals.size() != vertices.size()) {
    throw InputError(std::to_string(normals.size()) + " normals for " +
                     std::to_string(vertices.size()) + " vertices");
  }
  for (std::size_t t = 0; t < triangles.size(); ++t) {
    for (std::uint32_t v : triangles[t]) {
      if (v >= vertices.size()) {
        throw InputError("triangle " + std::to_string(t) + " uses vertex " + std::to_string(v) +
                         " of " + std::to_string(vertices.size()));
      }
    }
  }
}

void TriangleMesh::ComputeVertexNormals() {
  normals.assign(vertices.size(), Eigen::Vector3f::Zero());  // reuses the storage
  for (const auto& t : triangles) {
    const Eigen::Vector3f &a = vertices[t[0]], &b = vertices[t[1]], &c = vertices[t[2]];
    const Eigen::Vector3f area_normal = (b - a).cross(c - a);  // twice the area, along n
    for (const std::uint32_t v : t) normals[v] += area_normal;
  }
  for (Eigen::Vector3f& normal : normals) {
    const float norm = normal.norm();
    normal = norm > 0 ? Eigen::Vector3f(normal / norm) : Eigen::Vector3f::Constant(NAN);
  }
}

double TriangleMesh::SignedVolume() const {
  double volume = 0;
  for (const auto& t : triangles) {
    const Eigen::Vector3d a = vertices[t[0]].cast<double>(), b = vertices[t[1]].cast<double>(),
                          c = vertices[t[2]].cast<double>();
    volume += a.dot(b.cross(c));
  }
  return volume / 6;
}

}  // namespace keepout
