// `keepout demo`: the main job on the built-in scene. Until the nephrectomy simulation lands it
// runs the first stage of the pipeline end to end: a simulated surgeon draws a safety area with
// the master arm (pointer, clutch, gripper), keepout selects the tissue points inside it, checks
// the answer against the thesis's PNPOLY, and writes what a researcher would look at.

#include <algorithm>
#include <chrono>
#include <cstdio>
#include <filesystem>
#include <vector>

#include "apps/commands.h"

#include "keepout/camera/camera_yaml.h"
#include "keepout/cloud/cloud_io.h"
#include "keepout/common/error.h"
#include "keepout/pointer/lasso_pointer.h"
#include "keepout/render/selection_view.h"
#include "keepout/selection/lasso_json.h"
#include "keepout/selection/pnpoly.h"
#include "keepout/selection/select_points.h"
#include "keepout/sim/scripted_master.h"
#include "keepout/sim/synthetic_scene.h"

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

}  // namespace

int RunDemo(const DemoOptions& options) {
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

  // 4. What a researcher looks at, and the inputs to rerun the selection by hand.
  WritePointCloud(out / "cloud.pcd", cloud);
  WriteCameraYaml(out / "camera.yaml", camera, CameraYamlFlavour::kRos);
  WriteLassoJson(out / "lasso.json", *lasso);
  WritePointCloud(out / "selected.ply", ExtractPoints(cloud, result.indices));
  WritePng(out / "selection.png", RenderSelectionView(cloud, camera, *lasso, result.indices));
  std::printf("wrote     %s/{selection.png, selected.ply, cloud.pcd, camera.yaml, lasso.json}\n",
              out.c_str());
  std::printf(
      "again     build/bin/keepout select --cloud %s/cloud.pcd --camera %s/camera.yaml --lasso "
      "%s/lasso.json "
      "--out %s/selected.txt --json\n",
      out.c_str(), out.c_str(), out.c_str(), out.c_str());
  return 0;
}

}  // namespace keepout::apps
