#include "apps/trial_output.h"

#include <unistd.h>

#include <cmath>
#include <cstdio>
#include <optional>

#include "apps/commands.h"
#include <nlohmann/json.hpp>

#include "keepout/common/error.h"
#include "keepout/render/ar_overlay.h"

namespace keepout::apps {

NephrectomyTask MakeTask(const SceneOptions& options) {
  if (!(options.focal_px > 0) || !(options.baseline_mm > 0)) {
    throw InputError("--focal-px and --baseline-mm must be > 0");
  }
  const StereoRig rig = DefaultEndoscopeRig(options.focal_px, options.baseline_mm * 1e-3);
  if (options.depth != "exact" && options.depth != "stereo") {
    throw InputError("--depth '" + options.depth + "': expected exact or stereo");
  }
  const DepthSource depth = options.depth == "stereo" ? DepthSource::kStereo : DepthSource::kExact;
  if (options.kidney.empty()) {
    if (!options.tumour.empty() || !options.arteries.empty()) {
      throw InputError("--tumour and --arteries need --kidney");
    }
    return NephrectomyTask(MakeNephrectomyScene(), rig, depth);
  }
  SceneMeshes files;
  files.kidney = options.kidney;
  files.tumour = options.tumour;
  files.arteries = options.arteries;
  files.scale = options.scale;
  return NephrectomyTask(LoadNephrectomyScene(files), rig, depth);
}

TrialRow ToRow(const TrialResult& r) {
  return {ModalityName(r.modality), std::to_string(r.participant), r.repetition,  r.collisions,
          r.collision_time_s,       r.healthy_removed_pct,         r.task_time_s, r.completed};
}

std::string FormatReportJson(const std::vector<TrialResult>& results, double skill, unsigned seed) {
  nlohmann::ordered_json trials = nlohmann::ordered_json::array();
  for (const TrialResult& r : results) {
    nlohmann::ordered_json t;
    t["modality"] = ModalityName(r.modality);
    t["participant"] = r.participant;
    t["collisions"] = r.collisions;
    t["collision_time_s"] = r.collision_time_s;
    t["healthy_removed_pct"] = r.healthy_removed_pct;
    t["task_time_s"] = r.task_time_s;
    t["completed"] = r.completed;
    t["repetition"] = r.repetition;
    t["max_penetration_mm"] = r.max_penetration_m * 1e3;
    t["peak_force_N"] = r.peak_force_N;
    t["drawing_time_s"] = r.drawing_time_s;
    t["volume_points"] = r.volume_points;
    trials.push_back(t);
  }
  nlohmann::ordered_json json;
  json["trials"] = trials;
  json["participant_skill"] = skill;
  json["seed"] = seed;
  return json.dump(2) + "\n";
}

std::string FormatTrajectoryCsv(const TrialResult& result, const TrialRecording& recording,
                                bool header) {
  std::string out;
  if (header) {
    out = "t,x,y,z,fx,fy,fz,distance,modality,volume_distance,cutting,colliding\n";
  }
  char line[256];
  for (const TrialSample& s : recording.samples) {
    std::snprintf(line, sizeof line, "%.3f,%.6f,%.6f,%.6f,%.5f,%.5f,%.5f,%.6f,%s,%.6g,%d,%d\n", s.t,
                  s.tool_C.x(), s.tool_C.y(), s.tool_C.z(), s.force_C.x(), s.force_C.y(),
                  s.force_C.z(), s.artery_clearance_m, ModalityName(result.modality),
                  std::isfinite(s.volume_distance_m) ? s.volume_distance_m : INFINITY,
                  s.cutting ? 1 : 0, s.colliding ? 1 : 0);
    out += line;
  }
  return out;
}

namespace {

// The organised cloud's point at a pixel, or failing that the first with depth in the growing
// squares around it, up to 7 x 7 (an outline vertex can fall where there is no depth).
std::optional<Eigen::Vector3d> PointNear(const PointCloud& cloud, const Eigen::Vector2d& pixel) {
  const long col = std::lround(pixel.x()), row = std::lround(pixel.y());
  for (long r = 0; r < 4; ++r) {
    for (long y = row - r; y <= row + r; ++y) {
      for (long x = col - r; x <= col + r; ++x) {
        if (x < 0 || y < 0 || x >= static_cast<long>(cloud.width) ||
            y >= static_cast<long>(cloud.height)) {
          continue;
        }
        const Eigen::Vector3f& p =
            cloud.points[static_cast<std::size_t>(y) * cloud.width + static_cast<std::size_t>(x)];
        if (p.allFinite()) return p.cast<double>();
      }
    }
  }
  return std::nullopt;
}

}  // namespace

cv::Mat RenderTrialOverlay(const NephrectomyTask& task, const TrialRecording& recording,
                           bool right) {
  ArOverlay overlay;
  const PointCloud& cloud = task.area_cloud();
  if (recording.lasso) {
    for (const std::uint32_t i : recording.selected) {
      if (cloud.points[i].allFinite()) overlay.region_C.push_back(cloud.points[i].cast<double>());
    }
    // The outline on the tissue: each vertex at the nearest pixel with depth.
    for (const Eigen::Vector2d& v : recording.lasso->vertices()) {
      if (const auto p = PointNear(cloud, v)) overlay.lasso_C.push_back(*p);
    }
  }
  const std::size_t cut = std::min(recording.snapshot_cut_points, recording.cut_C.size());
  overlay.cut_C.assign(recording.cut_C.begin(), recording.cut_C.begin() + static_cast<long>(cut));
  for (const std::size_t b : recording.cut_breaks) {
    if (b < cut) overlay.cut_breaks.push_back(b);
  }
  overlay.has_tool = true;
  overlay.tool_C = recording.snapshot.tool_C;
  overlay.tool_in_contact = recording.snapshot.cutting;
  overlay.proximity_m = recording.snapshot.volume_distance_m;
  if (!right) return RenderArOverlay(task.left().colour, task.rig().left, overlay);
  return RenderArOverlay(task.right().colour, task.rig().right, overlay, task.rig().R,
                         task.rig().T);
}

void Progress(const std::string& label, std::size_t done, std::size_t total) {
  // A log (not a terminal) gets a line at every tenth, not a redrawn bar.
  if (!isatty(fileno(stderr))) {
    if (total == 0 || (10 * done / total != 10 * (done - 1) / total) || done == total) {
      std::fprintf(stderr, "%s %zu/%zu\n", label.c_str(), done, total);
    }
    return;
  }
  constexpr int kWidth = 30;
  const int filled = total ? static_cast<int>(kWidth * done / total) : kWidth;
  std::fprintf(stderr, "\r%s [%s%s] %zu/%zu", label.c_str(),
               std::string(static_cast<std::size_t>(filled), '#').c_str(),
               std::string(static_cast<std::size_t>(kWidth - filled), '.').c_str(), done, total);
  if (done == total) std::fprintf(stderr, "\n");
  std::fflush(stderr);
}

}  // namespace keepout::apps
