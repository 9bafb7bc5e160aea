// `keepout demo`: the main job. The virtual partial nephrectomy of thesis chapter 4 on the
// built-in scene: one unconstrained and one constrained trial by a default simulated participant,
// through the library's own pointer, selection, safety volume and haptic loop.

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <string>
#include <vector>

#include "apps/commands.h"
#include "apps/progress.h"
#include "apps/scene_task.h"
#include "apps/trial_files.h"
#include "apps/trial_overlay.h"

#include "keepout/common/atomic_file.h"
#include "keepout/common/contract.h"
#include "keepout/common/error.h"
#include "keepout/render/selection_view.h"
#include "keepout/sim/nephrectomy_trial.h"
#include "keepout/study/cut_plot.h"

namespace keepout::apps {
namespace {

double SecondsSince(std::chrono::steady_clock::time_point start) {
  return std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
}

}  // namespace

int RunDemo(const DemoOptions& options) {
  namespace fs = std::filesystem;
  RequireAbove("--time-limit", options.time_limit_s, 0);
  const TissueMotion motion = MakeMotion(options.scene);
  const fs::path out = options.out_dir;

  // 1. The scene and the endoscope's view of it. The organ meshes are read before --out is
  // made, so that a bad mesh leaves nothing behind.
  auto start = std::chrono::steady_clock::now();
  const NephrectomyTask task = MakeTask(options.scene);
  std::error_code error;
  fs::create_directories(out, error);
  if (error) throw InputError("--out " + out.string() + ": " + error.message());
  const SiteMap& map = task.map();
  double narrowest = INFINITY;
  for (const double gap : map.passage) narrowest = std::min(narrowest, gap);
  std::printf(
      "scene     %s: tumour of %.0f mm² on the kidney, %zu arteries, narrowest passage %.2f mm, "
      "%.0f mm from the endoscope (built in %.1f s)\n",
      options.scene.kidney.empty() ? "built in" : options.scene.kidney.c_str(),
      map.tumour_area_m2 * 1e6, task.scene().arteries.size(), narrowest * 1e3,
      task.scene().site_C.norm() * 1e3, SecondsSince(start));
  // The stereo pipeline on the pair, against the exact depth (computed once: with --depth
  // stereo the task already holds it).
  const PointCloud stereo = options.scene.depth == DepthSource::kStereo
                                ? task.area_cloud()
                                : StereoCloud(task.rig(), task.left(), task.right());
  std::vector<double> dz;
  for (std::size_t i = 0; i < stereo.points.size(); ++i) {
    if (stereo.points[i].allFinite() && task.left().cloud.points[i].allFinite()) {
      dz.push_back(std::abs(stereo.points[i].z() - task.left().cloud.points[i].z()));
    }
  }
  std::sort(dz.begin(), dz.end());
  std::printf(
      "endoscope %dx%d stereo pair, %.0f mm baseline; SGBM on it recovers %zu depths, median "
      "error %.2f mm against the exact cloud; the safety area uses the %s cloud\n",
      task.rig().left.width, task.rig().left.height, task.rig().baseline_m() * 1e3, dz.size(),
      dz.empty() ? NAN : dz[dz.size() / 2] * 1e3, options.scene.depth == DepthSource::kStereo ? "stereo" : "exact");

  // 2. The two trials.
  const Participant participant = MakeParticipant(1, options.seed);
  TrialConfig config;
  config.time_limit_s = options.time_limit_s;
  config.reactions = options.reactions;
  config.motion = motion;
  ApplyAreaOptions(options.scene, &config);
  PrintMotion(motion, AreaMotionNote(options.scene));
  std::vector<TrialResult> results;
  TrialRecording unconstrained, constrained;
  for (const Modality modality : {Modality::kUnconstrained, Modality::kConstrained}) {
    start = std::chrono::steady_clock::now();
    TrialRecording& recording = modality == Modality::kConstrained ? constrained : unconstrained;
    std::fprintf(stderr, "trial     participant %d (skill %.2f), %s...\n", participant.id,
                 participant.skill, ModalityName(modality));
    results.push_back(task.Run(modality, participant, 1, config, &recording));
    const TrialResult& r = results.back();
    std::printf("trial     %-13s %s in %.1f s of simulated time (%zu ticks at 1 kHz, %.1f s)%s\n",
                ModalityName(modality), r.completed ? "cut round the tumour" : "stopped",
                r.task_time_s, static_cast<std::size_t>(r.task_time_s * 1e3), SecondsSince(start),
                modality == Modality::kConstrained
                    ? (", after drawing the area (" + std::to_string(r.volume_points) +
                       " points) in " + std::to_string(static_cast<int>(r.drawing_time_s)) + " s")
                          .c_str()
                    : "");
  }

  // 3. The table, as thesis §4.2 records it.
  std::printf("\n%-14s %10s %14s %12s %10s %9s %9s %8s\n", "modality", "collisions",
              "collision (s)", "healthy (%)", "time (s)", "completed", "deepest", "peak");
  for (const TrialResult& r : results) {
    std::printf("%-14s %10d %14.2f %12.1f %10.1f %9s %6.2f mm %6.2f N\n", ModalityName(r.modality),
                r.collisions, r.collision_time_s, r.healthy_removed_pct, r.task_time_s,
                r.completed ? "yes" : "no", r.max_penetration_m * 1e3, r.peak_force_N);
  }
  if (motion.moving()) {
    std::printf(
        "\nvolume    the protected artery surface lay up to %.2f mm (p95) from the keep-out "
        "solid's surface while the tissue moved\n",
        results[1].volume_error_p95_m * 1e3);
    if (std::isfinite(results[1].volume_latency_p95_s)) {
      std::printf(
          "follow    %d frames followed (%d with the area lost); each frame's volume was live "
          "%.1f ms (p95) after the frame arrived\n",
          results[1].followed_frames, results[1].lost_frames,
          results[1].volume_latency_p95_s * 1e3);
    }
  }
  // Which way the force pushed: along the tissue's normal (out of the kidney, lifting the tool)
  // or across it (sideways, off the artery's flank), over the ticks with a force.
  double along = 0, across = 0;
  std::size_t pushed = 0;
  for (const TrialSample& sample : constrained.samples) {
    if (!(sample.force_C.norm() > 0)) continue;
    const double normal = sample.force_C.dot(task.scene().normal_C);
    along += normal;
    across += (sample.force_C - normal * task.scene().normal_C).norm();
    ++pushed;
  }
  if (pushed > 0) {
    std::printf("\nforce     in %zu of %zu samples; mean %.3f N along the tissue's normal, %.3f N "
                "across it (sideways)\n",
                pushed, constrained.samples.size(), along / static_cast<double>(pushed),
                across / static_cast<double>(pushed));
  } else {
    std::printf("\nforce     none in the constrained trial%s\n",
                options.reactions ? " (the surgeon stepped away at the cues first; try "
                                    "--reactions off)"
                                  : "");
  }
  std::printf("\n");

  // 4. Files.
  WriteFileAtomically(out / "report.json",
                      FormatReportJson(results, participant.skill, options.seed, motion));
  WriteFileAtomically(out / "trajectory.csv",
                      FormatTrajectoryCsv(results[0], unconstrained, true) +
                          FormatTrajectoryCsv(results[1], constrained, false));
  WritePng(out / "overlay_left.png", RenderTrialOverlay(task, constrained, false));
  WritePng(out / "overlay_right.png", RenderTrialOverlay(task, constrained, true));
  WritePng(out / "unconstrained_left.png", RenderTrialOverlay(task, unconstrained, false));
  WritePng(out / "endoscope_left.png", task.left().colour);
  WritePng(out / "endoscope_right.png", task.right().colour);
  // Thesis Fig. 4.11: the tumour's outline, the arteries' near walls and both cuts, from above.
  std::vector<PlotPath> paths(4);
  paths[0] = {"tumour", {}, "#d4a017"};
  paths[1] = {"artery wall nearest the tumour", {}, "#c0392b"};
  for (int k = 0; k <= SiteMap::kBins; ++k) {
    const std::size_t bin = static_cast<std::size_t>(k % SiteMap::kBins);
    const Eigen::Vector2d dir = SiteMap::Direction(k);
    paths[0].points.push_back(map.tumour_centre + map.tumour_radius[bin] * dir);
    if (std::isfinite(map.passage[bin])) {
      paths[1].points.push_back(map.tumour_centre +
                                (map.tumour_radius[bin] + map.passage[bin]) * dir);
    } else if (!paths[1].points.empty() && paths[1].points.back().allFinite()) {
      paths[1].points.push_back(Eigen::Vector2d::Constant(NAN));  // a gap in the line
    }
  }
  paths[2] = {"unconstrained cut", {}, "#7f8c8d"};
  paths[3] = {"constrained cut", {}, "#2471a3"};
  for (const Eigen::Vector3d& p : unconstrained.cut_C)
    paths[2].points.push_back(task.scene().ToPlane(p));
  for (const Eigen::Vector3d& p : constrained.cut_C)
    paths[3].points.push_back(task.scene().ToPlane(p));
  std::string figure = ", cut_paths.png";
  try {
    WriteCutPathsPlot(out, "cut_paths.png", paths,
                      "Cut paths around the tumour (thesis Fig. 4.11)");
  } catch (const InputError& e) {
    figure.clear();
    std::fprintf(stderr, "demo: no cut_paths.png: %s\n", e.what());
  }
  std::printf(
      "wrote     %s/{report.json, trajectory.csv, overlay_left.png, overlay_right.png, "
      "unconstrained_left.png, endoscope_left.png, endoscope_right.png%s}\n"
      "          the overlays show the constrained trial at the tool's closest approach to an "
      "artery (%.1f s)\n"
      "next      build/bin/keepout study --out out/study   (10 participants x 3 repetitions, "
      "with the statistics)\n",
      out.c_str(), figure.c_str(), constrained.snapshot.t);
  return 0;
}

}  // namespace keepout::apps
