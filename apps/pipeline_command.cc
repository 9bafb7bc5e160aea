// `keepout pipeline`: the pipeline end to end on the synthetic tissue scene, with timings: a
// simulated surgeon draws a safety area with the master arm
// (pointer, clutch, gripper), keepout selects the tissue points inside it (checked against the
// thesis's PNPOLY), turns them into a safety volume, and a simulated tool probes it through the
// haptic loop's own code, against the point set, its grid mesh and its Poisson mesh.

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <memory>
#include <string>
#include <vector>

#include "apps/commands.h"
#include "apps/poisson_samples.h"

#include "keepout/camera/camera_yaml.h"
#include "keepout/cloud/cloud_io.h"
#include "keepout/cloud/mesh_io.h"
#include "keepout/common/atomic_file.h"
#include "keepout/common/error.h"
#include "keepout/constraint/mesh_volume.h"
#include "keepout/constraint/point_set_volume.h"
#include "keepout/haptics/haptic_controller.h"
#include "keepout/pointer/lasso_pointer.h"
#include "keepout/render/selection_view.h"
#include "keepout/selection/lasso_json.h"
#include "keepout/selection/pnpoly.h"
#include "keepout/selection/select_points.h"
#include "keepout/sim/scripted_master.h"
#include "keepout/fixtures/synthetic_scene.h"
#include "keepout/surface/grid_mesh.h"
#include "keepout/surface/poisson.h"

namespace keepout::apps {
namespace {

template <typename F>
double MedianMs(int runs, const F& f) {
  std::vector<double> ms;
  for (int i = 0; i < runs; ++i) {
    const auto start = std::chrono::steady_clock::now();
    f();
    ms.push_back(std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - start)
                     .count());
  }
  std::sort(ms.begin(), ms.end());
  return ms[ms.size() / 2];
}

// A tool pushed along the ray of `p_C` (a tissue point) at 20 mm/s, from 5 mm in front of it to
// 5 mm inside, its pose arriving at 100 Hz into the 1 kHz loop, in simulated time. Returns the
// force at each tick; rows t,f,d go to `csv`.
std::vector<double> Probe(const SafetyVolume& volume, const Eigen::Vector3d& p_C,
                          std::string* csv) {
  HapticController controller{HapticConfig{}};
  const Eigen::Vector3d ray = p_C.normalized();
  std::vector<double> force;
  ToolSample tool;
  char line[96];
  for (int tick = 0; tick <= 800; ++tick) {
    const double t = tick * 1e-3;
    if (tick % 10 == 0) {
      const double depth = t < 0.3 ? -0.005 : std::min(0.005, -0.005 + 0.02 * (t - 0.3));
      const Eigen::Vector3d x = p_C + depth * ray;
      tool.stamp_s = 1.0 + t;
      tool.p_CT = x;
    }
    const HapticOutput out = controller.Step(1.0 + t, tool, &volume);
    force.push_back(out.f_C.norm());
    std::snprintf(line, sizeof line, "%.3f,%.6f,%.6g\n", t, out.f_C.norm(), out.d_m);
    *csv += line;
  }
  return force;
}

}  // namespace

int RunPipeline(const PipelineOptions& options) {
  namespace fs = std::filesystem;
  const fs::path out = options.out_dir;
  std::error_code error;
  fs::create_directories(out, error);
  if (error) throw InputError("--out " + out.string() + ": " + error.message());

  // 1. The scene: the da Vinci console's 640x480 view of a tissue surface 90 mm away, with a
  //    dome (a kidney pole) rising 12 mm towards the camera.
  const CameraModel camera = CameraModel::Pinhole(640, 480, 560.0, 560.0, 319.5, 239.5);
  TissueSurface surface;
  surface.seed = options.seed;
  const PointCloud cloud = RenderTissueSurface(camera, surface);
  std::printf(
      "scene     %zux%zu organised cloud, tissue at %.0f mm with a %.0f mm dome (%.0f%% of pixels "
      "without depth)\n",
      cloud.width, cloud.height, surface.base_depth_m * 1e3, surface.dome_height_m * 1e3,
      surface.hole_fraction * 100);

  // 2. The surgeon draws the safety area around the dome with the left master arm.
  PointerConfig config;
  config.workspace = MasterWorkspace::LeftMtm();
  config.image_width = camera.width;
  config.image_height = camera.height;
  const std::vector<Eigen::Vector2d> intended =
      HandDrawnLoop(64, {320, 240}, 95, 150, options.seed);
  MasterScript script;
  script.seed = options.seed;
  ScriptSummary summary;
  const std::vector<MasterSample> samples =
      TraceOutlineWithMaster(intended, config, script, &summary);
  LassoPointer pointer(config);
  std::optional<Lasso> lasso;
  for (const MasterSample& sample : samples) {
    const PointerUpdate update = pointer.Update(sample);
    if (update.event == PointerEvent::kLassoRejected)
      throw InputError("the drawn lasso was rejected: " + update.reason);
    if (update.event == PointerEvent::kLassoClosed) lasso = update.lasso;
  }
  if (!lasso) throw InputError("the simulated surgeon never closed the lasso");
  std::printf(
      "pointer   %zu master samples at %.0f Hz over %.1f s, %d clutch reposition, lasso of %zu "
      "vertices\n",
      summary.samples, script.sample_rate_hz, summary.duration_s, summary.clutch_repositions,
      lasso->size());

  // 3. Selection, against the thesis's algorithm on the same data.
  SelectionResult result;
  const double ours_ms = MedianMs(15, [&] { result = SelectPoints(cloud, camera, *lasso); });
  std::vector<std::uint32_t> reference;
  const double pnpoly_ms =
      MedianMs(3, [&] { reference = SelectPointsPnpoly(cloud, camera, *lasso, true); });
  const bool agree = reference == result.indices;
  std::printf("selection %s\n", result.Describe().c_str());
  std::printf(
      "          keepout %.3f ms, thesis PNPOLY %.1f ms (median): %.0fx faster; answers %s\n",
      ours_ms, pnpoly_ms, pnpoly_ms / ours_ms, agree ? "identical" : "DIFFER");
  if (!agree) throw InputError("keepout and PNPOLY disagree; please report this");

  // 4. The safety volume, and what the surgeon feels: a tool pushed into the dome's top.
  const auto t0 = std::chrono::steady_clock::now();
  const std::unique_ptr<PointSetVolume> volume =
      PointSetVolume::FromOrganisedSelection(cloud, result.indices);
  const auto t1 = std::chrono::steady_clock::now();
  const TriangleMesh mesh = TriangulateGrid(cloud, result.indices);
  const MeshVolume mesh_volume(mesh);
  const auto t2 = std::chrono::steady_clock::now();
  // The thesis's other surface: Poisson over the same points and normals, trimmed at 2 mm.
  std::vector<Eigen::Vector3f> selected_points;
  for (const std::uint32_t i : result.indices) selected_points.push_back(cloud.points[i]);
  const PoissonSamples oriented = SamplesFromVolume(selected_points, *volume);
  PoissonStats poisson_stats;
  PoissonParams poisson_params;
  poisson_params.time_budget_s = 30;  // not the live path; a sanitizer build runs 10x slower
  const TriangleMesh poisson = ReconstructPoisson(
      oriented.points, oriented.normals, oriented.areas_m2, poisson_params, &poisson_stats);
  const MeshVolume poisson_volume(poisson);
  const auto t3 = std::chrono::steady_clock::now();
  auto ms = [](auto a, auto b) { return std::chrono::duration<double, std::milli>(b - a).count(); };
  std::printf(
      "volume    %zu points with normals in %.1f ms; grid mesh of %zu triangles, as a volume, in "
      "%.1f ms;\n          Poisson mesh (depth %d, trimmed at 2 mm) of %zu triangles, as a "
      "volume, in %.1f ms\n",
      volume->size(), ms(t0, t1), mesh.triangles.size(), ms(t1, t2), poisson_stats.depth,
      poisson.triangles.size(), ms(t2, t3));
  Eigen::Vector3d top = Eigen::Vector3d::Constant(NAN);
  for (int k = 0; k < 25 && !top.allFinite(); ++k) {  // the dome's top, or a pixel next to it
    const std::size_t row = 240 + static_cast<std::size_t>(k / 5),
                      col = 320 + static_cast<std::size_t>(k % 5);
    const std::size_t i = row * 640 + col;
    if (cloud.points[i].allFinite()) top = cloud.points[i].cast<double>();
  }
  std::string points_csv = "t,f,d\n", mesh_csv = "t,f,d\n", poisson_csv = "t,f,d\n";
  const std::vector<double> f_points = Probe(*volume, top, &points_csv);
  const std::vector<double> f_mesh = Probe(mesh_volume, top, &mesh_csv);
  const std::vector<double> f_poisson = Probe(poisson_volume, top, &poisson_csv);
  // 2 mm along the ray at 0.65 s, moving at 20 mm/s.
  std::printf(
      "haptics   a tool pushed 5 mm into the dome at 20 mm/s (100 Hz poses): 2 mm in, it "
      "feels %.2f N on the points, %.2f N on the grid mesh and %.2f N on the Poisson mesh; at "
      "most %.2f N (the 4 N cap)\n",
      f_points[650], f_mesh[650], f_poisson[650],
      std::max({*std::max_element(f_points.begin(), f_points.end()),
                *std::max_element(f_mesh.begin(), f_mesh.end()),
                *std::max_element(f_poisson.begin(), f_poisson.end())}));

  // 5. What a researcher looks at, and the inputs to rerun the selection by hand.
  WriteMesh(out / "selected_mesh.ply", mesh);
  WriteFileAtomically(out / "probe_points.csv", points_csv);
  WriteFileAtomically(out / "probe_mesh.csv", mesh_csv);
  WriteMesh(out / "selected_poisson.ply", poisson);
  WriteFileAtomically(out / "probe_poisson.csv", poisson_csv);
  WritePointCloud(out / "cloud.pcd", cloud);
  WriteCameraYaml(out / "camera.yaml", camera, CameraYamlFlavour::kRos);
  WriteLassoJson(out / "lasso.json", *lasso);
  WritePointCloud(out / "selected.ply", ExtractPoints(cloud, result.indices));
  WritePng(out / "selection.png", RenderSelectionView(cloud, camera, *lasso, result.indices));
  std::printf(
      "wrote     %s/{selection.png, selected.ply, selected_mesh.ply, selected_poisson.ply, "
      "probe_points.csv, probe_mesh.csv, probe_poisson.csv, cloud.pcd, camera.yaml, "
      "lasso.json}\n",
      out.c_str());
  std::printf(
      "again     build/bin/keepout select --cloud %s/cloud.pcd --camera %s/camera.yaml --lasso "
      "%s/lasso.json "
      "--out %s/selected.txt --json\n",
      out.c_str(), out.c_str(), out.c_str(), out.c_str());
  return 0;
}

}  // namespace keepout::apps
