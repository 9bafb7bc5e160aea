// `keepout track`: the area tracker on a recorded stereo sequence. Each pair becomes an organised
// cloud (the stereo pipeline), the drawn area is followed through the left rectified images, and
// each frame's area and the cloud's points inside it are written out.

#include <algorithm>
#include <cctype>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <map>
#include <optional>
#include <string>
#include <vector>

#include "apps/commands.h"
#include "apps/csv_rows.h"
#include "apps/image_file.h"
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include "keepout/cloud/cloud_io.h"
#include "keepout/common/atomic_file.h"
#include "keepout/common/error.h"
#include "keepout/selection/lasso_json.h"
#include "keepout/selection/select_points.h"
#include "keepout/stereo/stereo_depth.h"
#include "keepout/tracking/area_tracker.h"

namespace keepout::apps {
namespace {

namespace fs = std::filesystem;

// The image files of a folder, in name order.
std::vector<fs::path> ImagesIn(const std::string& dir, const char* option) {
  std::error_code error;
  if (!fs::is_directory(dir, error))
    throw InputError(std::string(option) + " " + dir + ": not a folder");
  std::vector<fs::path> out;
  for (const fs::directory_entry& entry : fs::directory_iterator(dir, error)) {
    if (!entry.is_regular_file()) continue;
    std::string ext = entry.path().extension().string();
    std::transform(ext.begin(), ext.end(), ext.begin(),
                   [](unsigned char c) { return static_cast<char>(std::tolower(c)); });
    for (const char* known : {".png", ".jpg", ".jpeg", ".bmp", ".tif", ".tiff", ".ppm", ".pgm"}) {
      if (ext == known) out.push_back(entry.path());
    }
  }
  if (error) throw InputError(std::string(option) + " " + dir + ": " + error.message());
  if (out.empty()) {
    throw InputError(std::string(option) + " " + dir +
                     ": no image files (.png, .jpg, .bmp, .tif, .ppm, .pgm)");
  }
  std::sort(out.begin(), out.end());
  return out;
}

std::string Quoted(const std::string& text) {
  std::string out = "\"";
  for (const char c : text) out += c == '"' ? std::string("\"\"") : std::string(1, c);
  return out + "\"";
}

}  // namespace

int RunTrack(const TrackOptions& options) {
  // Everything is read and checked before the output folder is made.
  const std::vector<fs::path> lefts = ImagesIn(options.left_dir, "--left-dir");
  const std::vector<fs::path> rights = ImagesIn(options.right_dir, "--right-dir");
  if (lefts.size() != rights.size()) {
    throw InputError("--left-dir holds " + std::to_string(lefts.size()) +
                     " images and --right-dir " + std::to_string(rights.size()) +
                     ": each left image needs its right one");
  }
  bool rectified = false;
  const StereoRig rig = ReadCalibOption(options.calib_path, options.rectified, &rectified);
  SgbmParams sgbm;
  sgbm.half_resolution = options.half_resolution;
  const StereoDepth depth(rig, sgbm, rectified);
  const Lasso drawn = ReadLassoJson(options.lasso_path);
  // truth.csv (as `keepout frames` writes it): frame, t_s, vertex, u, v.
  std::map<int, std::vector<Eigen::Vector2d>> truth;
  if (!options.truth_path.empty()) {
    for (const std::vector<double>& row :
         ReadNumberRows(options.truth_path, 5, "frame,t_s,vertex,u,v")) {
      const int frame = static_cast<int>(row[0]), vertex = static_cast<int>(row[2]);
      if (!(row[0] >= 0) || !(row[2] >= 0) || vertex >= static_cast<int>(drawn.size())) {
        throw InputError(options.truth_path + ": a row names frame " + std::to_string(row[0]) +
                         ", vertex " + std::to_string(row[2]) + "; the lasso has " +
                         std::to_string(drawn.size()) + " vertices");
      }
      auto& vertices = truth[frame];
      vertices.resize(drawn.size(), Eigen::Vector2d::Constant(NAN));
      vertices[static_cast<std::size_t>(vertex)] = {row[3], row[4]};
    }
  }
  TrackerConfig config;
  config.model = options.model;
  config.Validate();
  const fs::path out = options.out_dir;
  std::error_code error;
  fs::create_directories(out, error);
  if (error) throw InputError("--out " + out.string() + ": " + error.message());

  std::optional<AreaTracker> tracker;
  std::string csv =
      "frame,left_image,tracked,features,inliers,residual_px,selected_points,reason\n";
  std::vector<double> errors;
  int tracked = 0;
  for (std::size_t k = 0; k < lefts.size(); ++k) {
    const StereoFrame frame = depth.Compute(ReadImageFile(lefts[k].string(), cv::IMREAD_COLOR),
                                            ReadImageFile(rights[k].string(), cv::IMREAD_COLOR));
    const cv::Mat grey = AreaTracker::Grey(frame.left_rectified);
    if (!tracker) {
      tracker.emplace(grey, drawn, config);  // the area was drawn on the first frame
    } else {
      tracker->Update(grey);
    }
    const TrackStatus& status = tracker->status();
    tracked += status.tracked ? 1 : 0;
    const SelectionResult selection =
        SelectPoints(frame.cloud, depth.rectified_left(), tracker->lasso());
    PointCloud selected;
    selected.width = selection.indices.size();
    selected.height = 1;
    for (const std::uint32_t i : selection.indices)
      selected.points.push_back(frame.cloud.points[i]);
    char name[48];
    std::snprintf(name, sizeof name, "lasso_%04zu.json", k);
    WriteLassoJson(out / name, tracker->lasso());
    std::snprintf(name, sizeof name, "selected_%04zu.ply", k);
    WritePointCloud(out / name, selected);
    char row[160];
    std::snprintf(row, sizeof row, "%zu,%s,%d,%d,%d,%.3f,%zu,", k,
                  Quoted(lefts[k].filename().string()).c_str(), status.tracked ? 1 : 0,
                  status.features, status.inliers, status.residual_px, selection.indices.size());
    csv += row + Quoted(status.reason) + "\n";
    if (const auto it = truth.find(static_cast<int>(k)); it != truth.end()) {
      for (std::size_t i = 0; i < drawn.size(); ++i) {
        if (it->second[i].allFinite()) {
          errors.push_back((tracker->lasso().vertices()[i] - it->second[i]).norm());
        }
      }
    }
    if (k % 10 == 9 || k + 1 == lefts.size()) {
      std::fprintf(stderr, "track     %zu/%zu%s\n", k + 1, lefts.size(),
                   status.tracked ? "" : (": lost: " + status.reason).c_str());
    }
  }
  WriteFileAtomically(out / "track.csv", csv);
  double p95 = NAN, worst = NAN;
  if (!errors.empty()) {
    std::sort(errors.begin(), errors.end());
    p95 = errors[errors.size() * 95 / 100];
    worst = errors.back();
  }
  if (options.json) {
    std::printf(
        "{\"frames\": %zu, \"tracked\": %d, \"vertex_error_p95_px\": %s, "
        "\"vertex_error_max_px\": %s}\n",
        lefts.size(), tracked, errors.empty() ? "null" : std::to_string(p95).c_str(),
        errors.empty() ? "null" : std::to_string(worst).c_str());
    return 0;
  }
  std::printf(
      "track     %zu frames, %d tracked -> %s/{track.csv, lasso_NNNN.json, "
      "selected_NNNN.ply}\n",
      lefts.size(), tracked, out.c_str());
  if (!errors.empty()) {
    std::printf("truth     the lasso's vertices against truth: p95 %.2f px, worst %.2f px\n", p95,
                worst);
  }
  return 0;
}

}  // namespace keepout::apps
