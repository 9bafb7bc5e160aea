#include "keepout/surface/grid_mesh.h"

#include <algorithm>
#include <array>
#include <cmath>
#include <limits>
#include <string>

#include <Eigen/Geometry>

#include "keepout/common/contract.h"
#include "keepout/common/error.h"

namespace keepout {

TriangleMesh TriangulateGrid(const PointCloud& cloud, const std::vector<std::uint32_t>& selected,
                             const GridMeshParams& params) {
  TriangleMesh mesh;
  TriangulateGrid(cloud, selected, params, mesh);
  return mesh;
}

void TriangulateGrid(const PointCloud& cloud, const std::vector<std::uint32_t>& selected,
                     const GridMeshParams& params, TriangleMesh& mesh) {
  if (!cloud.organized()) {
    throw InputError("grid mesh: the cloud is not organised (it needs WIDTH x HEIGHT, height > 1)");
  }
  cloud.Validate();
  RequireAbove("grid mesh: max_relative_jump", params.max_relative_jump, 0);
  const std::size_t w = cloud.width, n = cloud.size();
  for (const std::uint32_t i : selected) {
    if (i >= n) {
      throw InputError("grid mesh: index " + std::to_string(i) + " is outside the cloud of " +
                       std::to_string(n) + " points");
    }
  }
  // Work within the selection's bounding box of pixels only: a lasso over 20 % of the frame
  // touches a fifth of the grid.
  std::size_t r0 = 0, r1 = cloud.height - 1, c0 = 0, c1 = w - 1;
  if (!selected.empty()) {
    r0 = c0 = std::numeric_limits<std::size_t>::max();
    r1 = c1 = 0;
    for (const std::uint32_t i : selected) {
      r0 = std::min<std::size_t>(r0, i / w);
      r1 = std::max<std::size_t>(r1, i / w);
      c0 = std::min<std::size_t>(c0, i % w);
      c1 = std::max<std::size_t>(c1, i % w);
    }
  }
  const std::size_t bw = c1 - c0 + 1, bh = r1 - r0 + 1;
  auto local = [&](std::size_t i) { return (i / w - r0) * bw + (i % w - c0); };
  // Which points take part: selected, finite and in front of the camera. Scratch buffers are
  // kept per thread, so that a new lasso does not pay for fresh pages again.
  thread_local std::vector<char> use;
  thread_local std::vector<float> range;  // distance to the camera of each used point
  thread_local std::vector<std::uint32_t> vertex_of;
  use.assign(bw * bh, selected.empty() ? 1 : 0);
  for (const std::uint32_t i : selected) use[local(i)] = 1;
  const Eigen::Vector3f origin = params.camera_origin_C.cast<float>();
  range.resize(bw * bh);
  for (std::size_t r = r0; r <= r1; ++r) {
    for (std::size_t c = c0; c <= c1; ++c) {
      const std::size_t l = (r - r0) * bw + (c - c0);
      if (use[l] && !IsValidCameraPoint(cloud.points[r * w + c])) use[l] = 0;
      if (use[l]) range[l] = (cloud.points[r * w + c] - origin).norm();
    }
  }
  const auto jump = static_cast<float>(params.max_relative_jump);
  auto depth_ok = [&](std::size_t a, std::size_t b, std::size_t c) {
    const float da = range[local(a)], db = range[local(b)], dc = range[local(c)];
    const float lo = std::min({da, db, dc}), hi = std::max({da, db, dc});
    return hi - lo <= jump * lo;
  };
  mesh.vertices.clear();
  mesh.triangles.clear();
  const std::size_t expected = selected.empty() ? n : selected.size();
  mesh.vertices.reserve(expected);
  mesh.triangles.reserve(2 * expected);
  vertex_of.assign(bw * bh, std::numeric_limits<std::uint32_t>::max());
  auto vertex = [&](std::size_t i) {
    std::uint32_t& v = vertex_of[local(i)];
    if (v == std::numeric_limits<std::uint32_t>::max()) {
      v = static_cast<std::uint32_t>(mesh.vertices.size());
      mesh.vertices.push_back(cloud.points[i]);
    }
    return v;
  };
  auto add = [&](std::size_t a, std::size_t b, std::size_t c) {
    if (!depth_ok(a, b, c)) return;
    const Eigen::Vector3f &pa = cloud.points[a], &pb = cloud.points[b], &pc = cloud.points[c];
    const Eigen::Vector3f normal = (pb - pa).cross(pc - pa);
    if (!(normal.squaredNorm() > 0)) return;  // collinear points make no face
    const bool faces = normal.dot(origin - (pa + pb + pc) / 3) > 0;
    mesh.triangles.push_back(faces ? std::array{vertex(a), vertex(b), vertex(c)}
                                   : std::array{vertex(a), vertex(c), vertex(b)});
  };
  for (std::size_t r = r0; r < r1; ++r) {
    for (std::size_t c = c0; c < c1; ++c) {
      const std::size_t p00 = r * w + c, p01 = p00 + 1, p10 = p00 + w, p11 = p10 + 1;
      const std::size_t l00 = (r - r0) * bw + (c - c0);
      const int count = use[l00] + use[l00 + 1] + use[l00 + bw] + use[l00 + bw + 1];
      if (count == 4) {
        // The shorter diagonal makes the better pair of triangles.
        const float d1 = (cloud.points[p00] - cloud.points[p11]).squaredNorm();
        const float d2 = (cloud.points[p01] - cloud.points[p10]).squaredNorm();
        if (d1 <= d2) {
          add(p00, p11, p01);
          add(p00, p10, p11);
        } else {
          add(p00, p10, p01);
          add(p01, p10, p11);
        }
      } else if (count == 3) {
        std::array<std::size_t, 3> corners{};
        std::size_t k = 0;
        for (const std::size_t p : {p00, p01, p11, p10}) {
          if (use[local(p)]) corners[k++] = p;
        }
        add(corners[0], corners[1], corners[2]);
      }
    }
  }
  mesh.ComputeVertexNormals();  // area-weighted: all face the camera
}

}  // namespace keepout
