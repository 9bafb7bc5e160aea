// Selection benchmark: the thesis's PNPOLY loop against keepout's raster selection, in one
// process, on the same data. Prints Google Benchmark's table, then medians and ratios.
//
//   build/bin/keepout bench selection [--benchmark_filter=REGEX] [--quick]

#include <cstdio>
#include <cstring>
#include <map>
#include <string>
#include <vector>

#include "bench/machine.h"
#include <benchmark/benchmark.h>

#include "keepout/camera/camera_model.h"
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
    std::printf("\nSelection, median ms (same process, same data)\n");
    std::printf("%-28s %12s %14s %14s %10s\n", "case", "pnpoly", "keepout 1 thr", "keepout all",
                "ratio");
    for (const auto& entry : ms_) {
      const std::string& name = entry.first;
      const std::map<std::string, double>& by_method = entry.second;
      auto get = [&](const char* m) {
        auto it = by_method.find(m);
        return it == by_method.end() ? -1.0 : it->second;
      };
      const double base = get("pnpoly"), one = get("keepout_1thread"), all = get("keepout");
      std::printf("%-28s %12.4f %14.4f %14.4f %9.0fx\n", name.c_str(), base, one, all,
                  all > 0 && base > 0 ? base / all : 0.0);
    }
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
  for (const Case& c : cases) {
    // Sanity: both methods must agree before their times mean anything.
    SelectionResult check = SelectPoints(c.cloud, c.camera, c.lasso);
    if (check.indices != SelectPointsPnpoly(c.cloud, c.camera, c.lasso, c.organised)) {
      std::fprintf(stderr, "bench selection: %s: keepout and PNPOLY disagree\n", c.name.c_str());
      return 1;
    }
    const bool slow = c.cloud.size() > 100000;
    auto* base =
        benchmark::RegisterBenchmark(("pnpoly/" + c.name).c_str(), [&c](benchmark::State& state) {
          for (auto _ : state) {
            benchmark::DoNotOptimize(SelectPointsPnpoly(c.cloud, c.camera, c.lasso, c.organised));
          }
        });
    base->Unit(benchmark::kMillisecond)
        ->UseRealTime()
        ->Repetitions(slow ? std::min(3, repetitions) : repetitions)
        ->ReportAggregatesOnly(true);
    if (slow) base->Iterations(1);
    for (int threads : {1, 0}) {
      auto* ours = benchmark::RegisterBenchmark(
          ((threads == 1 ? "keepout_1thread/" : "keepout/") + c.name).c_str(),
          [&c, threads](benchmark::State& state) {
            SelectionOptions options;
            options.threads = threads;
            for (auto _ : state)
              benchmark::DoNotOptimize(SelectPoints(c.cloud, c.camera, c.lasso, options));
          });
      ours->Unit(benchmark::kMillisecond)
          ->UseRealTime()
          ->Repetitions(repetitions)
          ->ReportAggregatesOnly(true)
          ->MinTime(quick ? 0.01 : 0.2);
    }
  }
  int bench_argc = static_cast<int>(args.size());
  benchmark::Initialize(&bench_argc, args.data());
  RatioReporter reporter;
  benchmark::RunSpecifiedBenchmarks(&reporter);
  benchmark::Shutdown();
  return 0;
}
