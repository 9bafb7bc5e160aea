// Closest-point benchmark: keepout's k-d tree and BVH against VTK's locators (vtkCellLocator is
// the thesis's choice), in one process, on the same data and queries. Prints build time, mean and
// p99.9 query latency, and the ratio of means.
//
//   build/bin/keepout bench closest [--queries N] [--max-distance-mm D]
//
// Two query sets: independent random tool positions, and a tool path sampled at 1 kHz (what the
// haptic loop asks).

#include <vtkCellArray.h>
#include <vtkCellLocator.h>
#include <vtkNew.h>
#include <vtkPoints.h>
#include <vtkPolyData.h>
#include <vtkStaticCellLocator.h>
#include <vtkStaticPointLocator.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <functional>
#include <limits>
#include <random>
#include <string>
#include <vector>

#include "bench/machine.h"

#include "keepout/cloud/triangle_mesh.h"
#include "keepout/proximity/mesh_index.h"
#include "keepout/proximity/point_set_index.h"

namespace keepout {
namespace {

using Clock = std::chrono::steady_clock;

// Tissue-like geometry: a wavy sheet 8 cm across, 9 cm from the camera.
double Height(double x, double y) { return 0.09 + 0.004 * std::sin(x * 150) * std::cos(y * 110); }

std::vector<Eigen::Vector3f> SurfacePoints(std::size_t n, std::uint32_t seed) {
  std::mt19937 rng(seed);
  std::uniform_real_distribution<double> u(-0.04, 0.04);
  std::vector<Eigen::Vector3f> points(n);
  for (auto& p : points) {
    const double x = u(rng), y = u(rng);
    p = Eigen::Vector3d(x, y, Height(x, y)).cast<float>();
  }
  return points;
}

TriangleMesh SurfaceMesh(int side) {
  TriangleMesh mesh;
  for (int r = 0; r < side; ++r) {
    for (int c = 0; c < side; ++c) {
      const double x = -0.04 + 0.08 * c / (side - 1), y = -0.04 + 0.08 * r / (side - 1);
      mesh.vertices.push_back(Eigen::Vector3d(x, y, Height(x, y)).cast<float>());
    }
  }
  for (int r = 0; r + 1 < side; ++r) {
    for (int c = 0; c + 1 < side; ++c) {
      const auto i = static_cast<std::uint32_t>(r * side + c), s = static_cast<std::uint32_t>(side);
      mesh.triangles.push_back({i, i + 1, i + s});
      mesh.triangles.push_back({i + 1, i + s + 1, i + s});
    }
  }
  return mesh;
}

// Tool-tip positions within `max_distance_m` (above or below) of the tissue, where the haptic loop
// asks.
std::vector<Eigen::Vector3d> Queries(std::size_t n, double max_distance_m, std::uint32_t seed) {
  std::mt19937 rng(seed);
  std::uniform_real_distribution<double> u(-0.045, 0.045), dz(-max_distance_m, max_distance_m);
  std::vector<Eigen::Vector3d> queries(n);
  for (auto& q : queries) {
    const double x = u(rng), y = u(rng);
    q = {x, y, Height(x, y) + dz(rng)};
  }
  return queries;
}

// A tool tip sampled at 1 kHz as the haptic loop sees it: sweeping the tissue at about 30 mm/s
// while rising and dipping `max_distance_m` about it once every 2 s.
std::vector<Eigen::Vector3d> ToolPath(std::size_t n, double max_distance_m) {
  std::vector<Eigen::Vector3d> queries(n);
  for (std::size_t i = 0; i < n; ++i) {
    const double t = static_cast<double>(i) * 1e-3, pi = 3.141592653589793;
    const double x = 0.035 * std::sin(2 * pi * 0.13 * t),
                 y = 0.035 * std::sin(2 * pi * 0.09 * t + 1);
    queries[i] = {x, y, Height(x, y) + max_distance_m * std::sin(2 * pi * 0.5 * t)};
  }
  return queries;
}

struct Timing {
  std::string method;
  double build_ms = 0, mean_us = 0, p99_us = 0, p999_us = 0;
  std::vector<double> distances;
};

Timing Measure(const std::string& method, const std::function<void()>& build,
               const std::function<double(const Eigen::Vector3d&)>& query,
               const std::vector<Eigen::Vector3d>& queries) {
  Timing t;
  t.method = method;
  const auto start = Clock::now();
  build();
  t.build_ms = std::chrono::duration<double, std::milli>(Clock::now() - start).count();
  for (int warm = 0; warm < 200; ++warm)
    query(queries[static_cast<std::size_t>(warm) % queries.size()]);
  std::vector<double> us;
  us.reserve(queries.size());
  t.distances.reserve(queries.size());
  for (const auto& q : queries) {
    const auto a = Clock::now();
    const double d = query(q);
    us.push_back(std::chrono::duration<double, std::micro>(Clock::now() - a).count());
    t.distances.push_back(d);
  }
  double sum = 0;
  for (double x : us) sum += x;
  t.mean_us = sum / static_cast<double>(us.size());
  std::sort(us.begin(), us.end());
  t.p99_us = us[std::min(us.size() - 1, us.size() * 99 / 100)];
  t.p999_us = us[std::min(us.size() - 1, us.size() * 999 / 1000)];
  return t;
}

vtkNew<vtkPolyData> ToVtk(const std::vector<Eigen::Vector3f>& vertices,
                          const std::vector<std::array<std::uint32_t, 3>>* triangles) {
  vtkNew<vtkPoints> points;
  points->SetDataTypeToDouble();
  for (const auto& v : vertices) points->InsertNextPoint(v.x(), v.y(), v.z());
  vtkNew<vtkCellArray> cells;
  if (triangles) {
    for (const auto& t : *triangles) {
      const vtkIdType ids[3] = {t[0], t[1], t[2]};
      cells->InsertNextCell(3, ids);
    }
  } else {
    for (vtkIdType i = 0; i < static_cast<vtkIdType>(vertices.size()); ++i)
      cells->InsertNextCell(1, &i);
  }
  vtkNew<vtkPolyData> data;
  data->SetPoints(points);
  if (triangles) {
    data->SetPolys(cells);
  } else {
    data->SetVerts(cells);
  }
  return data;
}

template <typename Locator>
std::function<double(const Eigen::Vector3d&)> CellQuery(Locator* locator) {
  return [locator](const Eigen::Vector3d& q) {
    double x[3] = {q.x(), q.y(), q.z()}, closest[3], dist2;
    vtkIdType cell;
    int sub;
    locator->FindClosestPoint(x, closest, cell, sub, dist2);
    return std::sqrt(dist2);
  };
}

// The thesis's vtkCellLocator and VTK's faster vtkStaticCellLocator on the same data.
void AddVtkCellLocators(vtkPolyData* data, const std::vector<Eigen::Vector3d>& queries,
                        std::vector<Timing>* timings) {
  vtkNew<vtkCellLocator> cell_locator;
  timings->push_back(Measure(
      "vtkCellLocator",
      [&] {
        cell_locator->SetDataSet(data);
        cell_locator->BuildLocator();
      },
      CellQuery(cell_locator.Get()), queries));
  vtkNew<vtkStaticCellLocator> static_cell;
  timings->push_back(Measure(
      "vtkStaticCellLocator",
      [&] {
        static_cell->SetDataSet(data);
        static_cell->BuildLocator();
      },
      CellQuery(static_cell.Get()), queries));
}

void Report(const std::string& name, const std::vector<Timing>& timings) {
  const Timing& ours = timings.front();
  for (const Timing& t : timings) {
    std::size_t disagree = 0;
    for (std::size_t i = 0; i < t.distances.size(); ++i) {
      if (std::abs(t.distances[i] - ours.distances[i]) > 1e-9) ++disagree;
    }
    char note[64] = "";
    if (disagree) std::snprintf(note, sizeof note, "(%zu answers differ)", disagree);
    std::printf("%-22s %-24s %10.1f %10.3f %10.3f %10.3f %8.1fx %s\n", name.c_str(),
                t.method.c_str(), t.build_ms, t.mean_us, t.p99_us, t.p999_us,
                t.mean_us / ours.mean_us, note);
  }
}

}  // namespace
}  // namespace keepout

int main(int argc, char** argv) {
  keepout::bench::PrintMachine();
  using namespace keepout;
  std::size_t query_count = 20000;
  double max_distance_mm = 10;
  for (int i = 1; i + 1 < argc; ++i) {
    if (std::strcmp(argv[i], "--queries") == 0) query_count = std::stoul(argv[i + 1]);
    if (std::strcmp(argv[i], "--max-distance-mm") == 0) max_distance_mm = std::stod(argv[i + 1]);
  }
  const std::vector<Eigen::Vector3d> queries = Queries(query_count, max_distance_mm * 1e-3, 99);
  std::printf(
      "Closest point, %zu queries within %.1f mm of a tissue-like surface (4 mm waves; same "
      "process, "
      "same data)\n",
      query_count, max_distance_mm);
  std::printf("%-22s %-24s %10s %10s %10s %10s %9s\n", "geometry", "method", "build ms", "mean us",
              "p99 us", "p99.9 us", "vs keepout");
  const std::vector<Eigen::Vector3d> path = ToolPath(query_count, max_distance_mm * 1e-3);
  for (std::size_t n : {10'000u, 100'000u, 1'000'000u}) {
    std::fprintf(stderr, "bench closest: %zu points...\n", n);
    const std::vector<Eigen::Vector3f> points = SurfacePoints(n, 7);
    std::unique_ptr<PointSetIndex> ours;
    std::vector<Timing> timings;
    timings.push_back(Measure(
        "keepout k-d tree", [&] { ours = std::make_unique<PointSetIndex>(points); },
        [&](const Eigen::Vector3d& q) { return ours->Nearest(q).distance; }, queries));
    vtkNew<vtkPolyData> data = ToVtk(points, nullptr);
    AddVtkCellLocators(data, queries, &timings);
    vtkNew<vtkStaticPointLocator> static_point;
    timings.push_back(Measure(
        "vtkStaticPointLocator",
        [&] {
          static_point->SetDataSet(data);
          static_point->BuildLocator();
        },
        [&](const Eigen::Vector3d& q) {
          double x[3] = {q.x(), q.y(), q.z()}, p[3];
          data->GetPoint(static_point->FindClosestPoint(x), p);
          return std::sqrt((p[0] - x[0]) * (p[0] - x[0]) + (p[1] - x[1]) * (p[1] - x[1]) +
                           (p[2] - x[2]) * (p[2] - x[2]));
        },
        queries));
    char name[32];
    std::snprintf(name, sizeof name, "%zu points", n);
    Report(name, timings);
    // Along the tool path, as the haptic loop asks.
    std::vector<Timing> along;
    along.push_back(Measure(
        "keepout k-d tree", [] {},
        [&](const Eigen::Vector3d& q) { return ours->Nearest(q).distance; }, path));
    vtkNew<vtkStaticCellLocator> static_cell;
    along.push_back(Measure(
        "vtkStaticCellLocator",
        [&] {
          static_cell->SetDataSet(data);
          static_cell->BuildLocator();
        },
        CellQuery(static_cell.Get()), path));
    std::snprintf(name, sizeof name, "%zu pts, tool path", n);
    Report(name, along);
  }
  std::fprintf(stderr, "bench closest: mesh...\n");
  const TriangleMesh mesh = SurfaceMesh(225);  // 2 x 224^2 = 100,352 triangles
  std::unique_ptr<MeshIndex> ours;
  std::vector<Timing> timings;
  timings.push_back(Measure(
      "keepout BVH", [&] { ours = std::make_unique<MeshIndex>(mesh); },
      [&](const Eigen::Vector3d& q) { return ours->Nearest(q).distance; }, queries));
  vtkNew<vtkPolyData> data = ToVtk(mesh.vertices, &mesh.triangles);
  AddVtkCellLocators(data, queries, &timings);
  char name[32];
  std::snprintf(name, sizeof name, "%zu triangles", mesh.triangles.size());
  Report(name, timings);
  return 0;
}
