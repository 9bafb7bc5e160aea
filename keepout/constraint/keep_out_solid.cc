#include "keepout/constraint/keep_out_solid.h"

#include <algorithm>
#include <array>
#include <cmath>
#include <deque>
#include <limits>
#include <optional>
#include <string>
#include <unordered_map>

#include "keepout/common/bucket_sort.h"
#include "keepout/common/contract.h"
#include "keepout/common/error.h"
#include "keepout/common/huge_page_allocator.h"

namespace keepout {
namespace {

constexpr double kNoDepth = std::numeric_limits<double>::quiet_NaN();

std::uint64_t EdgeKey(std::uint32_t a, std::uint32_t b) {
  if (a > b) std::swap(a, b);
  return (static_cast<std::uint64_t>(a) << 32) | b;
}

// The grid of pixels the solid covers, in a window of the image (width x height pixels from
// pixel (col0, row0); r and c below are the window's): which pixels are in it, and each one's
// surface point.
struct Footprint {
  int width = 0, height = 0;
  int row0 = 0, col0 = 0, image_width = 0;
  std::vector<char> in;                // pixel is part of the solid's footprint
  std::vector<Eigen::Vector3d> point;  // its surface point (NaN where not yet known)
  bool known(int r, int c) const { return point[Index(r, c)].allFinite(); }
  std::size_t Index(int r, int c) const { return static_cast<std::size_t>(r) * width + c; }
  bool inside(int r, int c) const { return r >= 0 && c >= 0 && r < height && c < width; }
  // The cloud's index of window pixel (r, c).
  std::size_t CloudIndex(int r, int c) const {
    return static_cast<std::size_t>(r + row0) * image_width + (c + col0);
  }
};

// Gives every footprint pixel without a surface point one: the mean depth of its known
// 8-neighbours, taken in order of distance from the known pixels (a breadth-first front), on the
// pixel's own camera ray.
void FillDepths(Footprint& f, const CameraModel& camera) {
  std::deque<std::size_t> front;
  std::vector<char> queued(f.in.size(), 0);
  for (int r = 0; r < f.height; ++r) {
    for (int c = 0; c < f.width; ++c) {
      const std::size_t i = f.Index(r, c);
      if (!f.in[i] || f.known(r, c)) continue;
      for (int dr = -1; dr <= 1 && !queued[i]; ++dr) {
        for (int dc = -1; dc <= 1; ++dc) {
          if (f.inside(r + dr, c + dc) && f.known(r + dr, c + dc)) {
            queued[i] = 1;
            front.push_back(i);
            break;
          }
        }
      }
    }
  }
  while (!front.empty()) {
    const std::size_t i = front.front();
    front.pop_front();
    const int r = static_cast<int>(i / f.width), c = static_cast<int>(i % f.width);
    double sum = 0;
    int count = 0;
    for (int dr = -1; dr <= 1; ++dr) {
      for (int dc = -1; dc <= 1; ++dc) {
        if (f.inside(r + dr, c + dc) && f.known(r + dr, c + dc)) {
          sum += f.point[f.Index(r + dr, c + dc)].z();
          ++count;
        }
      }
    }
    const auto ray = camera.Unproject(Eigen::Vector2d(c + f.col0, r + f.row0));
    if (count == 0 || !ray) {
      f.in[i] = 0;  // no ray through this pixel (far outside a distortion's valid range)
      continue;
    }
    f.point[i] = *ray * (sum / count);
    for (int dr = -1; dr <= 1; ++dr) {
      for (int dc = -1; dc <= 1; ++dc) {
        if (!f.inside(r + dr, c + dc)) continue;
        const std::size_t j = f.Index(r + dr, c + dc);
        if (f.in[j] && !queued[j] && !f.known(r + dr, c + dc)) {
          queued[j] = 1;
          front.push_back(j);
        }
      }
    }
  }
}

// Holes of the selection made only of pixels without depth belong to the footprint: flood the
// unselected pixels from the window's border and through every pixel that has depth; what the
// flood cannot reach is enclosed by selected pixels and has no depth of its own. (The window
// holds the selection with a margin: everything outside it is reached from the image's border,
// and so is the margin.)
void FillCloudHoles(Footprint& f, const PointCloud& cloud) {
  std::vector<char> reached(f.in.size(), 0);
  std::deque<std::size_t> queue;
  auto seed = [&](int r, int c) {
    const std::size_t i = f.Index(r, c);
    if (!f.in[i] && !reached[i]) {
      reached[i] = 1;
      queue.push_back(i);
    }
  };
  for (int c = 0; c < f.width; ++c) {
    seed(0, c);
    seed(f.height - 1, c);
  }
  for (int r = 0; r < f.height; ++r) {
    seed(r, 0);
    seed(r, f.width - 1);
  }
  // A valid point outside the lasso is outside by the surgeon's drawing: seed it too.
  for (int r = 0; r < f.height; ++r) {
    for (int c = 0; c < f.width; ++c) {
      if (IsValidCameraPoint(cloud.points[f.CloudIndex(r, c)])) seed(r, c);
    }
  }
  while (!queue.empty()) {
    const std::size_t i = queue.front();
    queue.pop_front();
    const int r = static_cast<int>(i / f.width), c = static_cast<int>(i % f.width);
    const int dr[4] = {-1, 1, 0, 0}, dc[4] = {0, 0, -1, 1};
    for (int k = 0; k < 4; ++k) {
      if (f.inside(r + dr[k], c + dc[k])) seed(r + dr[k], c + dc[k]);
    }
  }
  for (std::size_t i = 0; i < f.in.size(); ++i) {
    if (!f.in[i] && !reached[i]) f.in[i] = 1;
  }
}

// The surface's triangles over the footprint, wound to face the camera (negative signed area in
// (u, v) with v down, which is front-facing for a perspective camera), as pixel indices.
std::vector<std::array<std::size_t, 3>> GridTriangles(const Footprint& f) {
  std::vector<std::array<std::size_t, 3>> triangles;
  for (int r = 0; r + 1 < f.height; ++r) {
    for (int c = 0; c + 1 < f.width; ++c) {
      const std::size_t a = f.Index(r, c), b = f.Index(r, c + 1), d = f.Index(r + 1, c),
                        e = f.Index(r + 1, c + 1);
      const int count = f.in[a] + f.in[b] + f.in[d] + f.in[e];
      if (count == 4) {
        triangles.push_back({a, d, b});
        triangles.push_back({b, d, e});
      } else if (count == 3) {
        // The three corners, in the same (front-facing) turn: a, d, e, b is that order around.
        std::array<std::size_t, 3> t{};
        int k = 0;
        for (const std::size_t v : {a, d, e, b}) {
          if (f.in[v]) t[k++] = v;
        }
        triangles.push_back(t);
      }
    }
  }
  return triangles;
}

// Every undirected edge of the triangles as a sorted list of keys (vertex indices below
// `vertex_count`): a key that occurs once is a boundary edge. Grouped by the lower vertex, each
// vertex's few edges then in order (BucketSort): linear, where std::sort was a tenth of the solid.
using EdgeKeys = std::vector<std::uint64_t, HugePageAllocator<std::uint64_t>>;
EdgeKeys SortedEdgeKeys(const std::vector<std::array<std::size_t, 3>>& triangles,
                        std::size_t vertex_count) {
  EdgeKeys keys;
  keys.reserve(3 * triangles.size());
  for (const auto& t : triangles) {
    for (int i = 0; i < 3; ++i) {
      keys.push_back(
          EdgeKey(static_cast<std::uint32_t>(t[i]), static_cast<std::uint32_t>(t[(i + 1) % 3])));
    }
  }
  return BucketSort(
      keys, vertex_count, [](std::uint64_t key) { return key >> 32; },
      [](std::uint64_t x, std::uint64_t y) { return x < y; });
}

// Vertices where the triangles around them form more than one fan: more than two boundary
// edges meet there. `vertex_count` bounds the vertex indices.
std::vector<std::size_t> PinchedPixels(const std::vector<std::array<std::size_t, 3>>& triangles,
                                       std::size_t vertex_count) {
  const EdgeKeys keys = SortedEdgeKeys(triangles, vertex_count);
  std::vector<std::uint8_t> boundary(vertex_count, 0);
  for (std::size_t s = 0; s < keys.size();) {
    std::size_t e = s + 1;
    while (e < keys.size() && keys[e] == keys[s]) ++e;
    if (e - s == 1) {
      for (const std::uint64_t v : {keys[s] >> 32, keys[s] & 0xffffffffu}) {
        if (boundary[v] < 255) ++boundary[v];
      }
    }
    s = e;
  }
  std::vector<std::size_t> pinched;
  for (std::size_t v = 0; v < vertex_count; ++v) {
    if (boundary[v] > 2) pinched.push_back(v);
  }
  return pinched;
}

// Builds top, walls and bottom from a front-facing, manifold surface patch.
TriangleMesh Extrude(std::vector<Eigen::Vector3d> top,
                     const std::vector<std::array<std::uint32_t, 3>>& faces, double thickness) {
  const auto n = static_cast<std::uint32_t>(top.size());
  TriangleMesh mesh;
  mesh.vertices.reserve(2 * n);
  for (const Eigen::Vector3d& p : top) mesh.vertices.push_back(p.cast<float>());
  for (const Eigen::Vector3d& p : top) {
    mesh.vertices.push_back((p * ((p.z() + thickness) / p.z())).cast<float>());
  }
  // Directed top edges sorted by their undirected key: a key alone in its run is a boundary
  // edge, and its direction is the top face's.
  struct Directed {
    std::uint64_t key;
    std::uint32_t a, b;
  };
  std::vector<Directed, HugePageAllocator<Directed>> edges;
  edges.reserve(3 * faces.size());
  for (const auto& t : faces) {
    for (int i = 0; i < 3; ++i) {
      edges.push_back({EdgeKey(t[i], t[(i + 1) % 3]), t[i], t[(i + 1) % 3]});
    }
  }
  edges = BucketSort(
      edges, n, [](const Directed& d) { return d.key >> 32; },
      [](const Directed& x, const Directed& y) { return x.key < y.key; });
  std::size_t boundary = 0;
  for (std::size_t s = 0; s < edges.size();) {
    std::size_t e = s + 1;
    while (e < edges.size() && edges[e].key == edges[s].key) ++e;
    boundary += e - s == 1;
    s = e;
  }
  mesh.triangles.reserve(2 * faces.size() + 2 * boundary);
  for (const auto& t : faces) {
    mesh.triangles.push_back(t);
    mesh.triangles.push_back({t[0] + n, t[2] + n, t[1] + n});  // the bottom, facing away
  }
  for (std::size_t s = 0; s < edges.size();) {
    std::size_t e = s + 1;
    while (e < edges.size() && edges[e].key == edges[s].key) ++e;
    if (e - s == 1) {
      // The top face runs a -> b along this boundary edge; the wall runs b -> a.
      const std::uint32_t a = edges[s].a, b = edges[s].b;
      mesh.triangles.push_back({b, a, a + n});
      mesh.triangles.push_back({b, a + n, b + n});
    }
    s = e;
  }
  return mesh;
}

// The solid over selection `indices` (checked valid) in f's window, f.in and f.point not yet
// filled. nullopt if mending a pinch needs an image pixel outside the window: the caller widens
// it. (A window that is the whole image has no such pixel, so it always gives the solid.)
std::optional<TriangleMesh> SolidInWindow(Footprint& f, const PointCloud& cloud,
                                          const CameraModel& camera,
                                          const std::vector<std::uint32_t>& indices,
                                          const KeepOutSolidParams& params,
                                          const std::string& selection) {
  const std::size_t pixels = static_cast<std::size_t>(f.width) * f.height;
  f.in.assign(pixels, 0);
  f.point.assign(pixels, Eigen::Vector3d::Constant(kNoDepth));
  for (const std::uint32_t i : indices) {
    const int r = static_cast<int>(i / cloud.width) - f.row0,
              c = static_cast<int>(i % cloud.width) - f.col0;
    f.in[f.Index(r, c)] = 1;
    f.point[f.Index(r, c)] = cloud.points[i].cast<double>();
  }
  FillCloudHoles(f, cloud);
  // Pinches are mended by adding the pinched pixel's neighbours (their own depth where the cloud
  // has it); each round only grows the footprint, so this ends.
  std::vector<std::array<std::size_t, 3>> triangles;
  for (int round = 0;; ++round) {
    FillDepths(f, camera);
    triangles = GridTriangles(f);
    const std::vector<std::size_t> pinched = PinchedPixels(triangles, f.in.size());
    if (pinched.empty() || round > 64) break;
    for (const std::size_t i : pinched) {
      const int r = static_cast<int>(i / f.width), c = static_cast<int>(i % f.width);
      for (int dr = -1; dr <= 1; ++dr) {
        for (int dc = -1; dc <= 1; ++dc) {
          if (!f.inside(r + dr, c + dc)) {
            const int image_r = r + dr + f.row0, image_c = c + dc + f.col0;
            const bool in_image = image_r >= 0 && image_c >= 0 &&
                                  image_r < static_cast<int>(cloud.height) &&
                                  image_c < static_cast<int>(cloud.width);
            if (in_image) return std::nullopt;
            continue;
          }
          const std::size_t j = f.Index(r + dr, c + dc);
          if (f.in[j]) continue;
          f.in[j] = 1;
          const Eigen::Vector3f& p = cloud.points[f.CloudIndex(r + dr, c + dc)];
          if (IsValidCameraPoint(p)) f.point[j] = p.cast<double>();
        }
      }
    }
  }
  if (triangles.empty()) {
    throw InputError("keep-out solid: " + selection + " covers no 2x2 block of pixels: draw a " +
                     "larger area");
  }
  // Compact the used pixels into vertices.
  std::vector<std::uint32_t> vertex_of(pixels, std::numeric_limits<std::uint32_t>::max());
  std::vector<Eigen::Vector3d> top;
  std::vector<std::array<std::uint32_t, 3>> faces;
  faces.reserve(triangles.size());
  for (const auto& t : triangles) {
    std::array<std::uint32_t, 3> face{};
    for (int k = 0; k < 3; ++k) {
      std::uint32_t& v = vertex_of[t[k]];
      if (v == std::numeric_limits<std::uint32_t>::max()) {
        v = static_cast<std::uint32_t>(top.size());
        top.push_back(f.point[t[k]]);
      }
      face[k] = v;
    }
    faces.push_back(face);
  }
  return Extrude(std::move(top), faces, params.thickness_m);
}

// The grid of every `step`-th pixel of every `step`-th row: its points, the camera that sees
// pixel (step c, step r) of `camera` as its pixel (c, r) (intrinsics over step: the same ray), and
// the selected pixels on it.
struct CoarseGrid {
  PointCloud cloud;
  CameraModel camera;
  std::vector<std::uint32_t> indices;
};

CoarseGrid EveryNthPixel(const PointCloud& cloud, const CameraModel& camera,
                         const std::vector<std::uint32_t>& indices, int step) {
  CoarseGrid grid;
  const auto n = static_cast<std::size_t>(step);
  const std::size_t width = (cloud.width + n - 1) / n, height = (cloud.height + n - 1) / n;
  std::vector<Eigen::Vector3f> points(width * height);
  for (std::size_t r = 0; r < height; ++r) {
    for (std::size_t c = 0; c < width; ++c)
      points[r * width + c] = cloud.points[(r * n) * cloud.width + c * n];
  }
  grid.cloud = PointCloud::Organized(width, height, std::move(points));
  grid.camera = camera;
  grid.camera.width = static_cast<int>(width);
  grid.camera.height = static_cast<int>(height);
  grid.camera.fx /= step;
  grid.camera.fy /= step;
  grid.camera.cx /= step;
  grid.camera.cy /= step;
  grid.camera.skew /= step;
  grid.camera.projection.topRows<2>() /= step;  // NaN (unset) stays NaN
  for (const std::uint32_t i : indices) {
    const std::size_t r = i / cloud.width, c = i % cloud.width;
    if (r % n == 0 && c % n == 0) {
      grid.indices.push_back(static_cast<std::uint32_t>((r / n) * width + c / n));
    }
  }
  return grid;
}

// The solid over selection `indices` (checked valid) of an organised cloud and its camera, worked
// in a window round the selection; a margin too narrow for the pinches' mending is widened (at
// the image, the window is the image: the same solid as over the whole image). `selection` is
// how errors name the selection.
TriangleMesh SolidOverGrid(const PointCloud& cloud, const CameraModel& camera,
                           const std::vector<std::uint32_t>& indices,
                           const KeepOutSolidParams& params, int first_margin,
                           const std::string& selection) {
  if (indices.empty()) {
    throw InputError("keep-out solid: " + selection + " covers no 2x2 block of pixels: draw a " +
                     "larger area");
  }
  constexpr int kUnset = std::numeric_limits<int>::max();
  int row_lo = kUnset, row_hi = -1, col_lo = kUnset, col_hi = -1;
  for (const std::uint32_t i : indices) {
    const int r = static_cast<int>(i / cloud.width), c = static_cast<int>(i % cloud.width);
    row_lo = std::min(row_lo, r);
    row_hi = std::max(row_hi, r);
    col_lo = std::min(col_lo, c);
    col_hi = std::max(col_hi, c);
  }
  for (int margin = first_margin;; margin *= 4) {
    Footprint f;
    f.image_width = static_cast<int>(cloud.width);
    f.row0 = std::max(0, row_lo - margin);
    f.col0 = std::max(0, col_lo - margin);
    f.height = std::min(static_cast<int>(cloud.height), row_hi + 1 + margin) - f.row0;
    f.width = std::min(static_cast<int>(cloud.width), col_hi + 1 + margin) - f.col0;
    std::optional<TriangleMesh> solid = SolidInWindow(f, cloud, camera, indices, params, selection);
    if (solid) return std::move(*solid);
  }
}

}  // namespace

void KeepOutSolidParams::Validate(std::string_view where) const {
  RequireAbove(std::string(where) + ".thickness_m", thickness_m, 0);
  RequireWithin(std::string(where) + ".pixel_step", pixel_step, 1, kMaxPixelStep);
}

TriangleMesh KeepOutSolidMesh(const PointCloud& cloud, const CameraModel& camera,
                              const std::vector<std::uint32_t>& indices,
                              const KeepOutSolidParams& params) {
  return internal::KeepOutSolidMeshInWindow(cloud, camera, indices, params, 4);
}

namespace internal {

TriangleMesh KeepOutSolidMeshInWindow(const PointCloud& cloud, const CameraModel& camera,
                                      const std::vector<std::uint32_t>& indices,
                                      const KeepOutSolidParams& params, int first_margin) {
  params.Validate();
  KEEPOUT_THROW_UNLESS(first_margin >= 1, first_margin);
  if (!cloud.organized()) throw InputError("keep-out solid: the cloud is not organised");
  if (cloud.width != static_cast<std::size_t>(camera.width) ||
      cloud.height != static_cast<std::size_t>(camera.height)) {
    throw InputError("keep-out solid: the cloud is " + std::to_string(cloud.width) + "x" +
                     std::to_string(cloud.height) + " but the camera is " +
                     std::to_string(camera.width) + "x" + std::to_string(camera.height));
  }
  for (const std::uint32_t i : indices) {
    if (i >= cloud.size()) {
      throw InputError("keep-out solid: index " + std::to_string(i) + " is out of range (" +
                       std::to_string(cloud.size()) + " points)");
    }
    if (!IsValidCameraPoint(cloud.points[i])) {
      throw InputError("keep-out solid: point " + std::to_string(i) + " is not a valid point");
    }
  }
  const std::string selection = "the selection (" + std::to_string(indices.size()) + " points";
  if (params.pixel_step == 1) {
    return SolidOverGrid(cloud, camera, indices, params, first_margin, selection + ")");
  }
  const CoarseGrid coarse = EveryNthPixel(cloud, camera, indices, params.pixel_step);
  return SolidOverGrid(coarse.cloud, coarse.camera, coarse.indices, params, first_margin,
                       selection + ", " + std::to_string(coarse.indices.size()) +
                           " of them on the pixel_step " + std::to_string(params.pixel_step) +
                           " grid; pixel_step 1 uses them all)");
}

}  // namespace internal

TriangleMesh KeepOutSolidMeshFromPoints(const std::vector<Eigen::Vector3f>& points_C,
                                        const CameraModel& camera,
                                        const KeepOutSolidParams& params) {
  camera.Validate();
  PointCloud grid = PointCloud::Organized(
      camera.width, camera.height,
      std::vector<Eigen::Vector3f>(static_cast<std::size_t>(camera.width) * camera.height,
                                   Eigen::Vector3f::Constant(NAN)));
  std::vector<std::uint32_t> indices;
  for (const Eigen::Vector3f& p : points_C) {
    if (!IsValidCameraPoint(p)) continue;
    const Eigen::Vector2d px = camera.Project(p.cast<double>());
    if (!px.allFinite() || !camera.InImage(px)) continue;
    const auto c = static_cast<std::size_t>(std::lround(px.x()));
    const auto r = static_cast<std::size_t>(std::lround(px.y()));
    const std::size_t i = r * grid.width + c;
    if (!IsValidCameraPoint(grid.points[i])) {
      indices.push_back(static_cast<std::uint32_t>(i));
      grid.points[i] = p;
    } else if (p.z() < grid.points[i].z()) {
      grid.points[i] = p;
    }
  }
  if (indices.empty()) {
    throw InputError("keep-out solid: none of the " + std::to_string(points_C.size()) +
                     " points projects into the camera's image");
  }
  return KeepOutSolidMesh(grid, camera, indices, params);
}

TriangleMesh CloseSurfacePatch(const TriangleMesh& patch, const KeepOutSolidParams& params) {
  params.Validate();
  patch.Validate();
  std::vector<Eigen::Vector3d> top;
  top.reserve(patch.vertices.size());
  for (std::size_t i = 0; i < patch.vertices.size(); ++i) {
    const Eigen::Vector3d p = patch.vertices[i].cast<double>();
    if (!p.allFinite() || !(p.z() > 0)) {
      throw InputError("keep-out solid: patch vertex " + std::to_string(i) +
                       " is not in front of the camera (z > 0)");
    }
    top.push_back(p);
  }
  std::vector<std::array<std::uint32_t, 3>> faces;
  faces.reserve(patch.triangles.size());
  for (const auto& t : patch.triangles) {
    const Eigen::Vector3d a = top[t[0]], b = top[t[1]], c = top[t[2]];
    const Eigen::Vector3d normal = (b - a).cross(c - a);
    if (!(normal.squaredNorm() > 0)) continue;
    const Eigen::Vector3d centroid = (a + b + c) / 3;
    faces.push_back(normal.dot(-centroid) >= 0 ? t
                                               : std::array<std::uint32_t, 3>{t[0], t[2], t[1]});
  }
  if (faces.empty()) throw InputError("keep-out solid: the patch has no triangle of non-zero area");
  std::vector<std::array<std::size_t, 3>> as_size;
  as_size.reserve(faces.size());
  std::unordered_map<std::uint64_t, int> edge_faces;
  std::unordered_map<std::uint64_t, int> directed;
  for (const auto& t : faces) {
    as_size.push_back({t[0], t[1], t[2]});
    for (int i = 0; i < 3; ++i) {
      const std::uint32_t a = t[i], b = t[(i + 1) % 3];
      if (++edge_faces[EdgeKey(a, b)] > 2) {
        throw InputError("keep-out solid: the patch has an edge with more than two faces");
      }
      if (++directed[(static_cast<std::uint64_t>(a) << 32) | b] > 1) {
        throw InputError(
            "keep-out solid: the patch folds over as seen from the camera (two faces run the "
            "same way along an edge once turned to face it)");
      }
    }
  }
  if (!PinchedPixels(as_size, top.size()).empty()) {
    throw InputError("keep-out solid: the patch has a vertex where two fans of faces meet");
  }
  return Extrude(std::move(top), faces, params.thickness_m);
}

std::unique_ptr<MeshVolume> MakeKeepOutSolid(const TriangleMesh& closed_solid) {
  return std::make_unique<MeshVolume>(closed_solid, Eigen::Vector3d::Zero(),
                                      MeshVolume::Orientation::kWinding);
}

}  // namespace keepout
