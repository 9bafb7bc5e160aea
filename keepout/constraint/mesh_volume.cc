#include "keepout/constraint/mesh_volume.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <numbers>
#include <string>

#include "keepout/common/bucket_sort.h"
#include "keepout/common/error.h"
#include "keepout/common/parallel.h"

namespace keepout {
namespace {

Eigen::Vector3d Vertex(const TriangleMesh& mesh, std::uint32_t i) {
  return mesh.vertices[i].cast<double>();
}

std::uint64_t EdgeKey(std::uint32_t a, std::uint32_t b) {
  if (a > b) std::swap(a, b);
  return (static_cast<std::uint64_t>(a) << 32) | b;
}

}  // namespace

TriangleMesh MeshVolume::KeptTriangles(const TriangleMesh& mesh) {
  mesh.Validate();
  for (std::size_t i = 0; i < mesh.vertices.size(); ++i) {
    if (!mesh.vertices[i].allFinite()) {
      throw InputError("mesh volume: vertex " + std::to_string(i) + " is not finite");
    }
  }
  TriangleMesh kept;
  kept.vertices = mesh.vertices;
  for (const auto& t : mesh.triangles) {
    const Eigen::Vector3d a = Vertex(mesh, t[0]), b = Vertex(mesh, t[1]), c = Vertex(mesh, t[2]);
    const double scale = std::max({(b - a).squaredNorm(), (c - a).squaredNorm(), 1e-300});
    if ((b - a).cross(c - a).squaredNorm() > 1e-24 * scale * scale) kept.triangles.push_back(t);
  }
  if (kept.triangles.empty()) {
    throw InputError("mesh volume: the mesh has no triangle of non-zero area (" +
                     std::to_string(mesh.triangles.size()) + " triangles given)");
  }
  return kept;
}

MeshVolume::MeshVolume(const TriangleMesh& mesh, const Eigen::Vector3d& camera_origin_C,
                       Orientation orientation, int threads)
    : mesh_(KeptTriangles(mesh)) {
  if (!camera_origin_C.allFinite()) {
    throw InputError("mesh volume: the camera origin the normals face must be finite, got (" +
                     std::to_string(camera_origin_C.x()) + ", " +
                     std::to_string(camera_origin_C.y()) + ", " +
                     std::to_string(camera_origin_C.z()) + ")");
  }
  // The index and the faces need only mesh_: side by side where there are two threads (the
  // index, the longer job, splits its own work in two as well). Small meshes are not worth a
  // thread.
  const int workers = mesh_.triangles.size() >= 8192 ? ResolveThreads(threads, 2) : 1;
  ForEachPart(workers, 2, [&](int, std::size_t first, std::size_t last) {
    for (std::size_t job = first; job < last; ++job) {
      if (job == 0) {
        index_ = MeshIndex(mesh_, workers);
      } else {
        BuildFaces(camera_origin_C, orientation);
      }
    }
  });
}

void MeshVolume::BuildFaces(const Eigen::Vector3d& camera_origin_C, Orientation orientation) {
  for (const auto& t : mesh_.triangles)
    for (const std::uint32_t v : t) bounds_.extend(Vertex(mesh_, v));
  const std::size_t n = mesh_.triangles.size();
  faces_.resize(n);
  vertex_normal_.assign(mesh_.vertices.size(), Eigen::Vector3d::Zero());
  vertex_on_boundary_.assign(mesh_.vertices.size(), 0);
  // Half-edges, sorted by their undirected edge: faces sharing an edge end up side by side.
  struct HalfEdge {
    std::uint64_t key;
    std::uint32_t face;
    std::uint32_t local;  // edge (v[local], v[local + 1]) of that face
  };
  // Tens of megabytes for a solid, touched once: on huge pages (see HugePageAllocator).
  using HalfEdges = std::vector<HalfEdge, HugePageAllocator<HalfEdge>>;
  HalfEdges half_edges;
  half_edges.reserve(3 * n);
  for (std::size_t f = 0; f < n; ++f) {
    Face& face = faces_[f];
    face.v = mesh_.triangles[f];
    const Eigen::Vector3d p[3] = {Vertex(mesh_, face.v[0]), Vertex(mesh_, face.v[1]),
                                  Vertex(mesh_, face.v[2])};
    // Edge i runs from corner i to corner i + 1.
    const Eigen::Vector3d e[3] = {p[1] - p[0], p[2] - p[1], p[0] - p[2]};
    const double length[3] = {e[0].norm(), e[1].norm(), e[2].norm()};
    Eigen::Vector3d normal = e[0].cross(-e[2]).normalized();
    if (orientation == Orientation::kTowardsCamera) {
      const Eigen::Vector3d centroid = (p[0] + p[1] + p[2]) / 3;
      if (normal.dot(camera_origin_C - centroid) < 0) normal = -normal;
    }
    face.normal = normal;
    // The angle at corner i (between edge i and the reversed edge i + 2) weighs this face's share
    // of the vertex's pseudo-normal; the third is pi minus the other two (the kept triangles
    // have no zero-length edge).
    const auto corner_angle = [&](int i) {
      const int before = (i + 2) % 3;
      return std::acos(std::clamp(-e[i].dot(e[before]) / (length[i] * length[before]), -1.0, 1.0));
    };
    const double a0 = corner_angle(0), a1 = corner_angle(1);
    const double angle[3] = {a0, a1, std::max(0.0, std::numbers::pi - a0 - a1)};
    for (int i = 0; i < 3; ++i) {
      vertex_normal_[face.v[i]] += angle[i] * normal;
      half_edges.push_back({EdgeKey(face.v[i], face.v[(i + 1) % 3]), static_cast<std::uint32_t>(f),
                            static_cast<std::uint32_t>(i)});
    }
  }
  // Sorted by (key, face): by the edge's lower vertex, then each vertex's few edges (a full sort
  // of 3n half-edges was a third of the build).
  half_edges = BucketSort(
      half_edges, mesh_.vertices.size(), [](const HalfEdge& h) { return h.key >> 32; },
      [](const HalfEdge& x, const HalfEdge& y) {
        return x.key != y.key ? x.key < y.key : x.face < y.face;
      });
  for (std::size_t s = 0; s < half_edges.size();) {
    std::size_t e = s + 1;
    while (e < half_edges.size() && half_edges[e].key == half_edges[s].key) ++e;
    // A run of one is a boundary edge; of two, an interior edge (a non-manifold edge with more
    // faces uses its first two).
    Eigen::Vector3d shared = Eigen::Vector3d::Zero();
    if (e - s >= 2)
      shared = faces_[half_edges[s].face].normal + faces_[half_edges[s + 1].face].normal;
    for (std::size_t h = s; h < e; ++h) {
      Face& face = faces_[half_edges[h].face];
      const std::uint32_t i = half_edges[h].local;
      face.boundary[i] = e - s == 1;
      if (face.boundary[i]) {
        face.edge_normal[i] = face.normal;
        vertex_on_boundary_[face.v[i]] = vertex_on_boundary_[face.v[(i + 1) % 3]] = 1;
        ++boundary_edges_;
      } else {
        face.edge_normal[i] = shared.norm() > 1e-12 ? shared.normalized() : face.normal;
      }
    }
    s = e;
  }
  for (Eigen::Vector3d& v : vertex_normal_) {
    if (v.norm() > 1e-12) v.normalize();
  }
}

double MeshVolume::ClearanceNear(const Eigen::Vector3d& x_C, std::uint32_t* hint,
                                 double relative_slack) const noexcept {
  if (boundary_edges_ > 0) {
    const SurfaceQuery q = QueryNear(x_C, *hint);
    *hint = q.feature;
    return q.d_m;
  }
  const ClosestPoint closest = index_.Nearest(x_C, *hint, relative_slack);
  if (!closest.found()) return std::numeric_limits<double>::infinity();
  *hint = closest.index;
  return closest.distance;
}

SurfaceQuery MeshVolume::QueryNear(const Eigen::Vector3d& x_C, std::uint32_t hint) const noexcept {
  SurfaceQuery out;
  out.d_m = std::numeric_limits<double>::infinity();
  const ClosestPoint closest = index_.Nearest(x_C, hint);
  if (!closest.found()) return out;
  out.feature = closest.index;
  const Face& face = faces_[closest.index];
  const Eigen::Vector3d a = Vertex(mesh_, face.v[0]), b = Vertex(mesh_, face.v[1]),
                        c = Vertex(mesh_, face.v[2]);
  // Barycentric coordinates of the closest point: which feature it lies on.
  const Eigen::Vector3d e0 = b - a, e1 = c - a, r = closest.point - a;
  const double d00 = e0.dot(e0), d01 = e0.dot(e1), d11 = e1.dot(e1);
  const double d20 = r.dot(e0), d21 = r.dot(e1);
  const double denominator = d00 * d11 - d01 * d01;
  const double wb = (d11 * d20 - d01 * d21) / denominator;
  const double wc = (d00 * d21 - d01 * d20) / denominator;
  const double w[3] = {1 - wb - wc, wb, wc};
  constexpr double kOnFeature = 1e-9;
  int zeros = 0, corner = -1;
  for (int i = 0; i < 3; ++i) {
    if (w[i] <= kOnFeature) {
      ++zeros;
    } else {
      corner = i;  // with two zeros, the one corner left
    }
  }
  Eigen::Vector3d pseudo = face.normal;
  bool on_boundary = false;
  if (zeros == 1) {
    // On the edge opposite the zero weight: edge (v[i], v[i+1]) is opposite corner i+2.
    int zero = 0;
    while (w[zero] > kOnFeature) ++zero;
    const int edge = (zero + 1) % 3;
    pseudo = face.edge_normal[edge];
    on_boundary = face.boundary[edge];
  } else if (zeros >= 2 && corner >= 0) {
    pseudo = vertex_normal_[face.v[corner]];
    on_boundary = vertex_on_boundary_[face.v[corner]] != 0;
  }
  const Eigen::Vector3d offset = x_C - closest.point;
  const double distance = offset.norm();
  if (on_boundary) {
    // Past the edge of an open patch the offset leaves the face's normal line.
    const double lateral = (offset - offset.dot(face.normal) * face.normal).norm();
    if (lateral > 1e-9 + 1e-6 * distance) return out;
  }
  if (!(distance > 0)) {
    out.c_C = closest.point;
    out.n_C = pseudo;
    out.d_m = 0;
    return out;
  }
  const double along = offset.dot(pseudo);
  const double sign = along >= 0 ? 1.0 : -1.0;
  if ((offset - along * pseudo).norm() <= 1e-9 + 1e-6 * distance) {
    // Straight above a face, or above a flat edge or vertex: push along the surface normal, not
    // along an offset that rounding tilts when the tool is close.
    out.n_C = pseudo;
    out.d_m = along;
  } else {
    out.n_C = sign * offset / distance;
    out.d_m = sign * distance;
  }
  out.c_C = x_C - out.d_m * out.n_C;
  return out;
}

}  // namespace keepout
