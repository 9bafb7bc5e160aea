// Selection benchmark: the thesis's PNPOLY loop, a plain scanline mask and one read of the cloud
// (the memory floor) against keepout's raster selection on each instruction set, in one process,
// on the same data. Prints Google Benchmark's table, then medians and ratios.
//
//   build/bin/keepout bench selection [--benchmark_filter=REGEX] [--quick]

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <functional>
#include <iterator>
#include <map>
#include <memory>
#include <string>
#include <vector>

#include "bench/machine.h"
#include <benchmark/benchmark.h>

#include "keepout/camera/camera_model.h"
#include "keepout/cloud/point_cloud.h"
#include "keepout/fixtures/synthetic_scene.h"
#include "keepout/selection/pnpoly.h"
#include "keepout/selection/select_points.h"

namespace keepout {
namespace {

struct Case {
  std::string name;
  PointCloud cloud;
  CameraModel camera;
  Lasso lasso;
  bool organised;
};

CameraModel Camera(int width, int height) {
  return CameraModel::Pinhole(width, height, 0.9 * width, 0.9 * width, (width - 1) / 2.0,
                              (height - 1) / 2.0);
}

Lasso LoopFor(const CameraModel& camera, int edges, std::uint32_t seed) {
  const Eigen::Vector2d centre(camera.width / 2.0, camera.height / 2.0);
  const double r = 0.45 * camera.height;
  return Lasso::FromVertices(HandDrawnLoop(edges, centre, 0.45 * r, r, seed));
}

std::vector<Case> MakeCases() {
  std::vector<Case> cases;
  // Table 3.1 of the thesis: points x lasso edges, unorganised (projection included).
  const int table[][2] = {{30, 45}, {307, 79}, {1358, 114}, {3125, 169}, {3960, 338}, {5699, 523}};
  const CameraModel vga = Camera(640, 480);
  for (const auto& row : table) {
    cases.push_back({"table3.1/" + std::to_string(row[0]) + "x" + std::to_string(row[1]),
                     RandomViewCloud(vga, static_cast<std::size_t>(row[0]), 0.06, 0.12, 7), vga,
                     LoopFor(vga, row[1], 3), false});
  }
  for (auto [w, h] : {std::pair{640, 480}, std::pair{1280, 1024}}) {
    const CameraModel camera = Camera(w, h);
    const PointCloud cloud = RenderTissueSurface(camera);
    for (int edges : {523, 1000}) {
      cases.push_back(
          {"organised/" + std::to_string(w) + "x" + std::to_string(h) + "x" + std::to_string(edges),
           cloud, camera, LoopFor(camera, edges, 5), true});
    }
  }
  const CameraModel sxga = Camera(1280, 1024);
  cases.push_back({"unorganised/1310720x1000",
                   RandomViewCloud(sxga, std::size_t{1280} * 1024, 0.06, 0.12, 9), sxga,
                   LoopFor(sxga, 1000, 11), false});
  return cases;
}

// The peer a user would write first: a plain even-odd scanline mask of the image (each row's
// crossings at the pixel centres, sorted, filled between pairs, as cv::fillPoly or a textbook
// does), then one lookup per point. For an organised cloud that is PNPOLY's answer at the pixel
// centres; for a projected cloud it rounds each point to its pixel, so it may differ near the
// edges (the bench prints by how many points).
class ScanlineMask {
 public:
  ScanlineMask(const Lasso& lasso, int width, int height)
      : width_(width), height_(height), mask_(static_cast<std::size_t>(width) * height, 0) {
    const auto& v = lasso.vertices();
    std::vector<double> xs;
    for (int row = 0; row < height; ++row) {
      xs.clear();
      const double y = row;
      for (std::size_t i = 0, j = v.size() - 1; i < v.size(); j = i++) {
        if ((v[i].y() > y) != (v[j].y() > y))
          // PNPOLY's own expression, operand for operand, so that the mask is exact.
          xs.push_back((v[j].x() - v[i].x()) * (y - v[i].y()) / (v[j].y() - v[i].y()) + v[i].x());
      }
      std::sort(xs.begin(), xs.end());
      std::uint8_t* line = mask_.data() + static_cast<std::size_t>(row) * width;
      for (std::size_t k = 0; k + 1 < xs.size(); k += 2) {
        const int from = std::max(0, static_cast<int>(std::ceil(xs[k])));
        int to = static_cast<int>(std::ceil(xs[k + 1])) - 1;  // the last column < xs[k + 1]
        to = std::min(to, width - 1);
        for (int col = from; col <= to; ++col) line[col] = 1;
      }
    }
  }
  std::vector<std::uint32_t> Select(const PointCloud& cloud, const CameraModel& camera,
                                    bool organised) const {
    std::vector<std::uint32_t> out;
    const PinholeProjector project(camera);
    for (std::size_t i = 0; i < cloud.size(); ++i) {
      const Eigen::Vector3f& p = cloud.points[i];
      if (!IsValidCameraPoint(p)) continue;
      std::size_t pixel = i;
      if (!organised) {
        double u, v;
        project(p.x(), p.y(), p.z(), &u, &v);
        const double col = std::floor(u + 0.5), row = std::floor(v + 0.5);
        if (!(col >= 0 && col < width_ && row >= 0 && row < height_)) continue;
        pixel = static_cast<std::size_t>(row) * width_ + static_cast<std::size_t>(col);
      }
      if (mask_[pixel]) out.push_back(static_cast<std::uint32_t>(i));
    }
    return out;
  }

 private:
  int width_, height_;
  std::vector<std::uint8_t> mask_;
};

// The memory floor: one pass over the cloud's bytes that does the least work with them (sums them
// as 64-bit words, which any compiler vectorises).
std::uint64_t ReadOnce(const PointCloud& cloud) {
  const std::size_t bytes = cloud.points.size() * sizeof(Eigen::Vector3f);
  std::uint64_t sum = 0;
  const auto* data = reinterpret_cast<const unsigned char*>(cloud.points.data());
  std::size_t i = 0;
  for (; i + 8 <= bytes; i += 8) {
    std::uint64_t word;
    std::memcpy(&word, data + i, 8);
    sum += word;
  }
  for (; i < bytes; ++i) sum += data[i];
  return sum;
}

// Collects the medians and prints the comparison after Google Benchmark's own table.
class RatioReporter : public benchmark::ConsoleReporter {
 public:
  void ReportRuns(const std::vector<Run>& runs) override {
    ConsoleReporter::ReportRuns(runs);
    for (const Run& run : runs) {
      if (run.run_type == Run::RT_Aggregate && run.aggregate_name != "median") continue;
      const std::string name = run.run_name.function_name;  // "<method>/<case...>"
      const auto slash = name.find('/');
      ms_[name.substr(slash + 1)][name.substr(0, slash)] =
          run.GetAdjustedRealTime() / benchmark::GetTimeUnitMultiplier(run.time_unit) * 1e3;
    }
  }
  void Finalize() override {
    ConsoleReporter::Finalize();
    std::printf(
        "\nSelection, median ms (same process, same data; 1 thr: one thread with that instruction "
        "set; best: the dispatch's choice on every thread, buffers reused; cold: SelectPoints "
        "with fresh buffers)\n");
    std::printf("%-28s %10s %9s %8s %8s %8s %8s %8s %8s | %8s %8s %8s\n", "case", "pnpoly",
                "scanline", "read", "scalar", "avx2", "avx512", "best", "cold", "/pnpoly",
                "/scanln", "x read");
    std::printf("%-28s %10s %9s %8s %8s %8s %8s %8s %8s |\n", "", "", "", "", "1 thr", "1 thr",
                "1 thr", "", "");
    for (const auto& entry : ms_) {
      const std::string& name = entry.first;
      const std::map<std::string, double>& by_method = entry.second;
      auto get = [&](const char* m) {
        auto it = by_method.find(m);
        return it == by_method.end() ? -1.0 : it->second;
      };
      const double base = get("pnpoly"), scan = get("scanline"), read = get("read"),
                   best = get("keepout");
      auto ratio = [](double a, double b) { return a > 0 && b > 0 ? a / b : 0.0; };
      std::printf("%-28s %10.4f %9.4f %8.4f %8.4f %8.4f %8.4f %8.4f %8.4f | %7.0fx %7.1fx %7.1fx\n",
                  name.c_str(), base, scan, read, get("scalar_1thread"), get("avx2_1thread"),
                  get("avx512_1thread"), best, get("cold"), ratio(base, best), ratio(scan, best),
                  ratio(best, read));
    }
    std::printf(
        "(-1: not run; an instruction set the CPU lacks is not run. /pnpoly and /scanln: "
        "the peer's time over best; x read: best over one read of the cloud)\n");
  }

 private:
  std::map<std::string, std::map<std::string, double>> ms_;
};

}  // namespace
}  // namespace keepout

int main(int argc, char** argv) {
  keepout::bench::PrintMachine();
  using namespace keepout;
  bool quick = false;
  std::vector<char*> args;
  for (int i = 0; i < argc; ++i) {
    if (std::strcmp(argv[i], "--quick") == 0)
      quick = true;
    else
      args.push_back(argv[i]);
  }
  std::fprintf(stderr, "bench selection: generating clouds and lassos...\n");
  static const std::vector<Case> cases = MakeCases();
  const int repetitions = quick ? 1 : 5;
  auto add = [&](const std::string& name, int repetitions_here, bool once,
                 std::function<void()> run) {
    auto* b = benchmark::RegisterBenchmark(name.c_str(), [run](benchmark::State& state) {
      for (auto _ : state) run();
    });
    b->Unit(benchmark::kMillisecond)->UseRealTime()->Repetitions(repetitions_here);
    b->ReportAggregatesOnly(true);
    if (once)
      b->Iterations(1);
    else
      b->MinTime(quick ? 0.01 : 0.2);
  };
  for (std::size_t k = 0; k < cases.size(); ++k) {
    const Case& c = cases[k];
    const ScanlineMask mask(c.lasso, c.camera.width, c.camera.height);
    // Sanity: every method must agree before their times mean anything.
    const std::vector<std::uint32_t> expected =
        SelectPointsPnpoly(c.cloud, c.camera, c.lasso, c.organised);
    for (const SelectionIsa isa :
         {SelectionIsa::kScalar, SelectionIsa::kAvx2, SelectionIsa::kAvx512}) {
      SelectionOptions options;
      options.isa = isa;
      if (SelectPoints(c.cloud, c.camera, c.lasso, options).indices != expected) {
        std::fprintf(stderr, "bench selection: %s: keepout (%s) and PNPOLY disagree\n",
                     c.name.c_str(), SelectionIsaName(isa));
        return 1;
      }
    }
    const std::vector<std::uint32_t> scanned = mask.Select(c.cloud, c.camera, c.organised);
    if (c.organised && scanned != expected) {
      std::fprintf(stderr, "bench selection: %s: the scanline mask and PNPOLY disagree\n",
                   c.name.c_str());
      return 1;
    }
    if (!c.organised) {
      std::vector<std::uint32_t> diff;
      std::set_symmetric_difference(scanned.begin(), scanned.end(), expected.begin(),
                                    expected.end(), std::back_inserter(diff));
      std::printf(
          "%s: the scanline mask (rounded to pixels) differs from PNPOLY in %zu of %zu "
          "points\n",
          c.name.c_str(), diff.size(), c.cloud.size());
    }
    const bool slow = c.cloud.size() > 100000;
    add("pnpoly/" + c.name, slow ? std::min(3, repetitions) : repetitions, slow, [&c] {
      benchmark::DoNotOptimize(SelectPointsPnpoly(c.cloud, c.camera, c.lasso, c.organised));
    });
    // The mask is drawn for each lasso, so its time counts, as keepout's raster's does.
    add("scanline/" + c.name, repetitions, false, [&c] {
      const ScanlineMask drawn(c.lasso, c.camera.width, c.camera.height);
      benchmark::DoNotOptimize(drawn.Select(c.cloud, c.camera, c.organised));
    });
    add("read/" + c.name, repetitions, false,
        [&c] { benchmark::DoNotOptimize(ReadOnce(c.cloud)); });
    for (const SelectionIsa isa :
         {SelectionIsa::kScalar, SelectionIsa::kAvx2, SelectionIsa::kAvx512}) {
      if (ResolveSelectionIsa(isa) != isa) continue;
      auto selector = std::make_shared<Selector>();
      add(std::string(SelectionIsaName(isa)) + "_1thread/" + c.name, repetitions, false,
          [&c, isa, selector] {
            SelectionOptions options;
            options.threads = 1;
            options.isa = isa;
            benchmark::DoNotOptimize(selector->Select(c.cloud, c.camera, c.lasso, options));
          });
    }
    auto selector = std::make_shared<Selector>();
    add("keepout/" + c.name, repetitions, false,
        [&c, selector] { benchmark::DoNotOptimize(selector->Select(c.cloud, c.camera, c.lasso)); });
    add("cold/" + c.name, repetitions, false,
        [&c] { benchmark::DoNotOptimize(SelectPoints(c.cloud, c.camera, c.lasso)); });
  }
  int bench_argc = static_cast<int>(args.size());
  benchmark::Initialize(&bench_argc, args.data());
  RatioReporter reporter;
  benchmark::RunSpecifiedBenchmarks(&reporter);
  benchmark::Shutdown();
  return 0;
}
