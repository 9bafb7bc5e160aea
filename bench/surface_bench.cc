// Surface benchmark: keepout's screened Poisson against PCL's pcl::Poisson (the thesis's choice,
// §3.4.3 and Table 3.2), and keepout's organised-grid mesh against PCL's OrganizedFastMesh, in one
// process, on the same points. Prints median times, their ratio, and the quality of each mesh:
// the mean and 95th-percentile distance of its vertices to the true surface, and the farthest
// vertex from any input point (faces where there is no tissue).
//
//   build/bin/keepout bench surface [--repeats N] [--depth D] [--quick]
//
// --depth sets keepout's depth (default 6); PCL runs at its default 8, and at 5.
//
// Inputs: a spherical cap (radius 30 mm, 110 mm from the camera, normals towards it) at the sizes
// of Table 3.2 and at 100 k points; the Stanford bunny and the ATAR kidney (their vertices and
// normals) when ../shared/data holds them; a 640 x 480 organised view with a 20 % region.

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <filesystem>
#include <functional>
#include <numbers>
#include <random>
#include <string>
#include <vector>

#include "bench/machine.h"
#include "bench/pcl_poisson.h"
#include <Eigen/Geometry>
#include <pcl/point_types.h>
#include <pcl/surface/organized_fast_mesh.h>

#include "keepout/cloud/mesh_io.h"
#include "keepout/cloud/point_cloud.h"
#include "keepout/proximity/mesh_index.h"
#include "keepout/proximity/point_set_index.h"
#include "keepout/surface/grid_mesh.h"
#include "keepout/surface/poisson.h"

namespace keepout {
namespace {

using Clock = std::chrono::steady_clock;
using V = Eigen::Vector3d;

int g_depth = PoissonParams{}.depth;  // ours (--depth)

double MedianMs(int repeats, const std::function<void()>& run) {
  std::vector<double> ms;
  for (int r = 0; r < repeats; ++r) {
    const auto start = Clock::now();
    run();
    ms.push_back(std::chrono::duration<double, std::milli>(Clock::now() - start).count());
  }
  std::sort(ms.begin(), ms.end());
  return ms[ms.size() / 2];
}

using bench::Cap;
using bench::Samples;

// Mean and 95th percentile of the vertices' distance to the truth, and the farthest vertex from
// an input point, all in mm.
struct Quality {
  double mean = 0, p95 = 0, farthest = 0;
};
Quality Measure(const std::vector<Eigen::Vector3f>& vertices,
                const std::function<double(const V&)>& distance_to_truth,
                const PointSetIndex& input) {
  Quality q;
  if (vertices.empty()) return q;
  std::vector<double> d;
  for (const auto& v : vertices) {
    d.push_back(distance_to_truth(v.cast<double>()) * 1e3);
    q.mean += d.back();
    q.farthest = std::max(q.farthest, input.Nearest(v.cast<double>()).distance * 1e3);
  }
  q.mean /= static_cast<double>(d.size());
  std::sort(d.begin(), d.end());
  q.p95 = d[static_cast<std::size_t>(0.95 * static_cast<double>(d.size() - 1))];
  return q;
}

// The same trimming rule as ours, applied to PCL's vertices afterwards (for a fair comparison).
std::vector<Eigen::Vector3f> Trimmed(const std::vector<Eigen::Vector3f>& vertices,
                                     const PointSetIndex& input, double trim_m) {
  std::vector<Eigen::Vector3f> kept;
  for (const auto& v : vertices) {
    if (input.Nearest(v.cast<double>()).distance <= trim_m) kept.push_back(v);
  }
  return kept;
}

void PrintQuality(const char* label, const Quality& q) {
  std::printf("    %-28s mean %.4f  p95 %.4f  farthest from the points %.2f mm\n", label, q.mean,
              q.p95, q.farthest);
}

void Compare(const std::string& name, const Samples& s,
             const std::function<double(const V&)>& truth, int repeats, double trim_m) {
  const PointSetIndex input(s.points);
  PoissonParams params;
  params.depth = g_depth;
  params.trim_distance_m = trim_m;
  params.time_budget_s = 60;
  PoissonStats stats;
  TriangleMesh ours;
  const double ours_ms = MedianMs(
      repeats, [&] { ours = ReconstructPoisson(s.points, s.normals, {}, params, &stats); });
  std::vector<Eigen::Vector3f> pcl8;
  const double pcl8_ms =
      MedianMs((repeats + 1) / 2, [&] { pcl8 = bench::PclPoisson(s, 8).vertices; });
  std::vector<Eigen::Vector3f> pcl5;
  const double pcl5_ms =
      MedianMs((repeats + 1) / 2, [&] { pcl5 = bench::PclPoisson(s, 5).vertices; });
  std::printf(
      "%-14s %7zu pts | keepout depth %d %8.1f ms (grid %dx%dx%d, %d it) | PCL depth 8 "
      "%8.1f ms (%5.1fx) | PCL depth 5 %7.1f ms (%4.1fx)\n",
      name.c_str(), s.points.size(), stats.depth, ours_ms, stats.grid_nodes[0], stats.grid_nodes[1],
      stats.grid_nodes[2], stats.iterations, pcl8_ms, pcl8_ms / ours_ms, pcl5_ms,
      pcl5_ms / ours_ms);
  std::printf(
      "    keepout: splat %.1f, solve %.1f, extract %.1f, refine %.1f, trim %.1f ms; %zu "
      "faces\n",
      stats.splat_ms, stats.solve_ms, stats.extract_ms, stats.refine_ms, stats.trim_ms,
      ours.triangles.size());
  PrintQuality("keepout (trimmed)", Measure(ours.vertices, truth, input));
  PrintQuality("PCL depth 8", Measure(pcl8, truth, input));
  if (trim_m > 0) {
    PrintQuality("PCL depth 8, trimmed as ours",
                 Measure(Trimmed(pcl8, input, trim_m), truth, input));
  }
  PrintQuality("PCL depth 5", Measure(pcl5, truth, input));
  std::fflush(stdout);
}

// Points sampled from a data mesh (uniformly by area, with their faces' normals) as the samples,
// the mesh itself as the truth.
void CompareDataMesh(const std::string& name, const std::filesystem::path& path, int repeats) {
  if (!std::filesystem::exists(path)) {
    std::printf("%-14s skipped: %s is absent\n", name.c_str(), path.c_str());
    return;
  }
  const TriangleMesh mesh = ReadMesh(path);
  std::vector<double> cumulative;
  double total = 0;
  for (const auto& t : mesh.triangles) {
    const Eigen::Vector3f &a = mesh.vertices[t[0]], &b = mesh.vertices[t[1]],
                          &c = mesh.vertices[t[2]];
    total += 0.5 * static_cast<double>((b - a).cross(c - a).norm());
    cumulative.push_back(total);
  }
  std::mt19937 rng(1);
  std::uniform_real_distribution<double> unit(0, 1);
  Samples s;
  while (s.points.size() < 20000) {
    const auto face = static_cast<std::size_t>(
        std::lower_bound(cumulative.begin(), cumulative.end(), unit(rng) * total) -
        cumulative.begin());
    const auto& t = mesh.triangles[std::min(face, mesh.triangles.size() - 1)];
    const V a = mesh.vertices[t[0]].cast<double>(), b = mesh.vertices[t[1]].cast<double>(),
            c = mesh.vertices[t[2]].cast<double>();
    const V normal = (b - a).cross(c - a);
    if (!(normal.norm() > 0)) continue;
    const double r1 = std::sqrt(unit(rng)), r2 = unit(rng);
    s.points.push_back(((1 - r1) * a + r1 * (1 - r2) * b + r1 * r2 * c).cast<float>());
    s.normals.push_back(normal.normalized().cast<float>());
  }
  const MeshIndex truth(mesh);
  Compare(
      name, s, [&](const V& x) { return truth.Nearest(x).distance; }, repeats, 0.002);
}

// A 640 x 480 view of a wavy surface; the region is a centred rectangle of 20 % of the pixels.
void CompareGrid(int repeats) {
  const std::size_t w = 640, h = 480;
  std::vector<Eigen::Vector3f> points(w * h);
  for (std::size_t r = 0; r < h; ++r) {
    for (std::size_t c = 0; c < w; ++c) {
      const V ray((static_cast<double>(c) - 319.5) / 600, (static_cast<double>(r) - 239.5) / 600,
                  1);
      const double z = 0.09 + 0.004 * std::sin(ray.x() * 12) * std::cos(ray.y() * 9);
      points[r * w + c] = (z * ray).cast<float>();
    }
  }
  const PointCloud cloud = PointCloud::Organized(w, h, points);
  std::vector<std::uint32_t> region;
  const std::size_t rw = 286, rh = 215, c0 = (w - rw) / 2, r0 = (h - rh) / 2;
  pcl::PointCloud<pcl::PointXYZ>::Ptr masked(new pcl::PointCloud<pcl::PointXYZ>(
      static_cast<std::uint32_t>(w), static_cast<std::uint32_t>(h), pcl::PointXYZ(NAN, NAN, NAN)));
  masked->is_dense = false;
  for (std::size_t r = r0; r < r0 + rh; ++r) {
    for (std::size_t c = c0; c < c0 + rw; ++c) {
      region.push_back(static_cast<std::uint32_t>(r * w + c));
      const auto& p = points[r * w + c];
      (*masked)(static_cast<std::uint32_t>(c), static_cast<std::uint32_t>(r)) =
          pcl::PointXYZ(p.x(), p.y(), p.z());
    }
  }
  // Cold: a fresh mesh each time (the pages are new); warm: a lasso drawn again into the same
  // mesh, as PCL's polygon list is reused below.
  TriangleMesh ours;
  const double cold_ms = MedianMs(repeats * 4, [&] { ours = TriangulateGrid(cloud, region); });
  const double ours_ms = MedianMs(repeats * 4, [&] { TriangulateGrid(cloud, region, {}, ours); });
  std::vector<pcl::Vertices> polygons;
  pcl::OrganizedFastMesh<pcl::PointXYZ> fast_mesh;
  fast_mesh.setInputCloud(masked);
  fast_mesh.setTriangulationType(pcl::OrganizedFastMesh<pcl::PointXYZ>::TRIANGLE_ADAPTIVE_CUT);
  const double pcl_ms = MedianMs(repeats * 4, [&] {
    polygons.clear();
    fast_mesh.reconstruct(polygons);
  });
  std::printf(
      "grid mesh      %7zu px (%.1f %% of 640x480) | keepout %.2f ms (a fresh mesh: "
      "%.2f ms), %zu faces with normals | PCL OrganizedFastMesh %.2f ms, %zu faces, no "
      "normals (%.1fx)\n",
      region.size(), 100.0 * static_cast<double>(region.size()) / (w * h), ours_ms, cold_ms,
      ours.triangles.size(), pcl_ms, polygons.size(), pcl_ms / ours_ms);
}

}  // namespace
}  // namespace keepout

int main(int argc, char** argv) {
  keepout::bench::PrintMachine();
  using namespace keepout;
  int repeats = 5;
  bool quick = false;
  for (int i = 1; i < argc; ++i) {
    if (!std::strcmp(argv[i], "--repeats") && i + 1 < argc) {
      repeats = std::max(1, std::atoi(argv[++i]));
    } else if (!std::strcmp(argv[i], "--depth") && i + 1 < argc) {
      g_depth = std::atoi(argv[++i]);
    } else if (!std::strcmp(argv[i], "--quick")) {
      quick = true;
    } else {
      std::fprintf(stderr, "usage: keepout bench surface [--repeats N] [--depth D] [--quick]\n");
      return 2;
    }
  }
  std::printf(
      "Surface reconstruction: keepout vs PCL, medians of %d runs (PCL: %d); distances "
      "in mm\n\n",
      repeats, (repeats + 1) / 2);
  CompareGrid(repeats);
  std::printf("\nPoisson on a spherical cap (radius 30 mm, 110 mm away), Table 3.2 sizes:\n");
  const V centre(0, 0, 0.11);
  auto sphere = [&](const V& x) { return std::abs((x - centre).norm() - 0.03); };
  std::vector<std::size_t> sizes = {30, 307, 1358, 3125, 3960, 5699, 100000};
  if (quick) sizes = {30, 5699, 100000};
  for (const std::size_t n : sizes) Compare("cap", Cap(n), sphere, repeats, 0.002);
  const std::filesystem::path data = KEEPOUT_SHARED_DATA_DIR;
  std::printf(
      "\nPoisson on data meshes (20,000 points sampled by area, face normals; truth: the mesh):\n");
  CompareDataMesh("bunny", data / "stanford-bunny-mesh" / "bunny.ply", repeats);
  CompareDataMesh("ATAR kidney", data / "atar-kidney" / "kidney.obj", repeats);
  return 0;
}
