// Closest-point benchmark: keepout's box tree and BVH against the peers a user would pick, in one
// process, on the same data and queries: VTK's locators (vtkCellLocator is the thesis's choice),
// CGAL's k-d tree and AABB tree, and nanoflann as a user would configure it (floats throughout).
// Prints build time, mean, p99 and p99.9 query latency, and the ratios of means and of p99s.
//
//   build/bin/keepout bench closest [--queries N] [--max-distance-mm D]
//
// Two query sets: independent random tool positions, and a tool path sampled at 1 kHz (what the
// haptic loop asks). Along the path, keepout passes the last answer as the hint, as the loop does
// (and so does CGAL's AABB tree, which takes one too). Each method runs the whole path once
// before it is timed, so that none is timed with the caches another one filled.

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

#include <nanoflann.hpp>

#ifdef KEEPOUT_BENCH_CGAL
#include <CGAL/AABB_traits.h>
#include <CGAL/AABB_tree.h>
#include <CGAL/AABB_triangle_primitive.h>
#include <CGAL/Orthogonal_k_neighbor_search.h>
#include <CGAL/Search_traits_3.h>
#include <CGAL/Simple_cartesian.h>
#endif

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
               const std::vector<Eigen::Vector3d>& queries, std::size_t warm_up = 200) {
  Timing t;
  t.method = method;
  const auto start = Clock::now();
  build();
  t.build_ms = std::chrono::duration<double, std::milli>(Clock::now() - start).count();
  for (std::size_t warm = 0; warm < warm_up; ++warm) query(queries[warm % queries.size()]);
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

// VTK's fastest cell locator, built and timed on `queries` (after `warm_up` of them).
void AddStaticCell(vtkPolyData* data, const std::vector<Eigen::Vector3d>& queries,
                   std::size_t warm_up, std::vector<Timing>* timings) {
  vtkNew<vtkStaticCellLocator> static_cell;
  timings->push_back(Measure(
      "vtkStaticCellLocator",
      [&] {
        static_cell->SetDataSet(data);
        static_cell->BuildLocator();
      },
      CellQuery(static_cell.Get()), queries, warm_up));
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
  AddStaticCell(data, queries, 200, timings);
}

// nanoflann as a user would set it up for a float cloud: float points, float queries, float
// distances, leaves of 10 (its default). Reported is the double distance to the sample it picks.
class NanoflannFloat {
 public:
  explicit NanoflannFloat(const std::vector<Eigen::Vector3f>& points)
      : cloud_{points}, tree_(3, cloud_, nanoflann::KDTreeSingleIndexAdaptorParams(10)) {}
  double Distance(const Eigen::Vector3d& q) const {
    const Eigen::Vector3f query = q.cast<float>();
    std::uint32_t index = 0;
    float d2 = 0;
    nanoflann::KNNResultSet<float, std::uint32_t> result(1);
    result.init(&index, &d2);
    tree_.findNeighbors(result, query.data(), nanoflann::SearchParams());
    return (cloud_.points[index].cast<double>() - q).norm();
  }

 private:
  struct Cloud {
    const std::vector<Eigen::Vector3f>& points;
    std::size_t kdtree_get_point_count() const { return points.size(); }
    float kdtree_get_pt(std::size_t i, std::size_t dim) const {
      return points[i][static_cast<Eigen::Index>(dim)];
    }
    template <class Box>
    bool kdtree_get_bbox(Box&) const {
      return false;
    }
  };
  using Tree = nanoflann::KDTreeSingleIndexAdaptor<nanoflann::L2_Simple_Adaptor<float, Cloud>,
                                                   Cloud, 3, std::uint32_t>;
  Cloud cloud_;
  Tree tree_;
};

#ifdef KEEPOUT_BENCH_CGAL
using CgalKernel = CGAL::Simple_cartesian<double>;

// CGAL's k-d tree (sliding midpoint, buckets of 10) with its exact nearest-neighbour search, as
// its manual shows it.
class CgalKdTree {
 public:
  explicit CgalKdTree(const std::vector<Eigen::Vector3f>& points) {
    std::vector<CgalKernel::Point_3> p;
    p.reserve(points.size());
    for (const auto& v : points) p.emplace_back(v.x(), v.y(), v.z());
    tree_.insert(p.begin(), p.end());
    tree_.build();
  }
  double Distance(const Eigen::Vector3d& q) const {
    const Search search(tree_, CgalKernel::Point_3(q.x(), q.y(), q.z()), 1);
    return std::sqrt(search.begin()->second);
  }

 private:
  using Traits = CGAL::Search_traits_3<CgalKernel>;
  using Search = CGAL::Orthogonal_k_neighbor_search<Traits>;
  Search::Tree tree_;
};

// CGAL's AABB tree over the triangles, with its distance queries accelerated (its internal k-d
// tree of reference points), as its manual shows it. Along a path it takes the last answer as
// its hint, like keepout.
class CgalAabbTree {
 public:
  explicit CgalAabbTree(const TriangleMesh& mesh) {
    const auto point = [&](std::uint32_t i) {
      const Eigen::Vector3f& v = mesh.vertices[i];
      return CgalKernel::Point_3(v.x(), v.y(), v.z());
    };
    triangles_.reserve(mesh.triangles.size());
    for (const auto& t : mesh.triangles)
      triangles_.emplace_back(point(t[0]), point(t[1]), point(t[2]));
    tree_.insert(triangles_.begin(), triangles_.end());
    tree_.build();
    tree_.accelerate_distance_queries();
  }
  double Distance(const Eigen::Vector3d& q) const {
    const CgalKernel::Point_3 p(q.x(), q.y(), q.z());
    return std::sqrt(CGAL::squared_distance(p, tree_.closest_point(p)));
  }
  double DistanceFromLast(const Eigen::Vector3d& q) {
    const CgalKernel::Point_3 p(q.x(), q.y(), q.z());
    last_ = have_last_ ? tree_.closest_point_and_primitive(p, last_)
                       : tree_.closest_point_and_primitive(p);
    have_last_ = true;
    return std::sqrt(CGAL::squared_distance(p, last_.first));
  }

 private:
  using Triangles = std::vector<CgalKernel::Triangle_3>;
  using Primitive = CGAL::AABB_triangle_primitive<CgalKernel, Triangles::const_iterator>;
  using Tree = CGAL::AABB_tree<CGAL::AABB_traits<CgalKernel, Primitive>>;
  Triangles triangles_;
  Tree tree_;
  Tree::Point_and_primitive_id last_;
  bool have_last_ = false;
};
#endif

// keepout along the tool path, as the loop asks (the last answer as the hint), then cold. Index is
// a PointSetIndex or a MeshIndex.
template <typename Index>
void AddOursAlongThePath(const Index& index, const std::string& what,
                         const std::vector<Eigen::Vector3d>& path, std::vector<Timing>* timings) {
  std::uint32_t last = ClosestPoint::kNone;
  timings->push_back(Measure(
      what + ", hinted", [] {},
      [&](const Eigen::Vector3d& q) {
        const ClosestPoint c = index.Nearest(q, last);
        last = c.index;
        return c.distance;
      },
      path, path.size()));
  timings->push_back(Measure(
      what + ", cold", [] {}, [&](const Eigen::Vector3d& q) { return index.Nearest(q).distance; },
      path, path.size()));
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
    std::printf("%-22s %-26s %10.1f %10.3f %10.3f %10.3f %8.2fx %8.2fx %s\n", name.c_str(),
                t.method.c_str(), t.build_ms, t.mean_us, t.p99_us, t.p999_us,
                t.mean_us / ours.mean_us, t.p99_us / ours.p99_us, note);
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
  std::printf("%-22s %-26s %10s %10s %10s %10s %9s %9s\n", "geometry", "method", "build ms",
              "mean us", "p99 us", "p99.9 us", "mean/ours", "p99/ours");
  const std::vector<Eigen::Vector3d> path = ToolPath(query_count, max_distance_mm * 1e-3);
  // 1,310,720 points: a 1280x1024 cloud.
  for (std::size_t n : {10'000u, 100'000u, 1'310'720u}) {
    std::fprintf(stderr, "bench closest: %zu points...\n", n);
    const std::vector<Eigen::Vector3f> points = SurfacePoints(n, 7);
    std::unique_ptr<PointSetIndex> ours;
    std::vector<Timing> timings;
    timings.push_back(Measure(
        "keepout box tree", [&] { ours = std::make_unique<PointSetIndex>(points); },
        [&](const Eigen::Vector3d& q) { return ours->Nearest(q).distance; }, queries));
    std::unique_ptr<NanoflannFloat> floats;
    timings.push_back(Measure(
        "nanoflann, floats", [&] { floats = std::make_unique<NanoflannFloat>(points); },
        [&](const Eigen::Vector3d& q) { return floats->Distance(q); }, queries));
#ifdef KEEPOUT_BENCH_CGAL
    std::unique_ptr<CgalKdTree> cgal;
    timings.push_back(Measure(
        "CGAL k-d tree", [&] { cgal = std::make_unique<CgalKdTree>(points); },
        [&](const Eigen::Vector3d& q) { return cgal->Distance(q); }, queries));
#endif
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
    // Along the tool path, as the haptic loop asks: with the last answer as the hint, and cold.
    std::vector<Timing> along;
    AddOursAlongThePath(*ours, "keepout box tree", path, &along);
    along.push_back(Measure(
        "nanoflann, floats", [] {}, [&](const Eigen::Vector3d& q) { return floats->Distance(q); },
        path, path.size()));
#ifdef KEEPOUT_BENCH_CGAL
    along.push_back(Measure(
        "CGAL k-d tree", [] {}, [&](const Eigen::Vector3d& q) { return cgal->Distance(q); }, path,
        path.size()));
#endif
    AddStaticCell(data, path, path.size(), &along);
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
#ifdef KEEPOUT_BENCH_CGAL
  std::unique_ptr<CgalAabbTree> aabb;
  timings.push_back(Measure(
      "CGAL AABB tree", [&] { aabb = std::make_unique<CgalAabbTree>(mesh); },
      [&](const Eigen::Vector3d& q) { return aabb->Distance(q); }, queries));
#endif
  vtkNew<vtkPolyData> data = ToVtk(mesh.vertices, &mesh.triangles);
  AddVtkCellLocators(data, queries, &timings);
  char name[32];
  std::snprintf(name, sizeof name, "%zu triangles", mesh.triangles.size());
  Report(name, timings);
  std::vector<Timing> along;
  AddOursAlongThePath(*ours, "keepout BVH", path, &along);
#ifdef KEEPOUT_BENCH_CGAL
  along.push_back(Measure(
      "CGAL AABB tree, hinted", [] {},
      [&](const Eigen::Vector3d& q) { return aabb->DistanceFromLast(q); }, path, path.size()));
#endif
  AddStaticCell(data, path, path.size(), &along);
  std::snprintf(name, sizeof name, "%zu tri, tool path", mesh.triangles.size());
  Report(name, along);
#ifndef KEEPOUT_BENCH_CGAL
  std::printf(
      "(CGAL not found at build time: its k-d tree and AABB tree were not measured; "
      "scripts/install-deps.sh bench installs it)\n");
#endif
  return 0;
}
