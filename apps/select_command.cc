#include <algorithm>
#include <cctype>
#include <chrono>
#include <cstdio>
#include <filesystem>
#include <string>

#include "apps/commands.h"

#include "keepout/camera/camera_yaml.h"
#include "keepout/cloud/cloud_io.h"
#include "keepout/common/atomic_file.h"
#include "keepout/common/error.h"
#include "keepout/selection/lasso_json.h"
#include "keepout/selection/select_points.h"

namespace keepout::apps {

int RunSelect(const SelectOptions& options) {
  std::string ext = std::filesystem::path(options.out_path).extension().string();
  std::transform(ext.begin(), ext.end(), ext.begin(),
                 [](unsigned char c) { return static_cast<char>(std::tolower(c)); });
  if (ext != ".txt" && ext != ".ply") {
    throw InputError("--out " + options.out_path + ": expected .txt (indices) or .ply (points)");
  }
  const PointCloud cloud = ReadPointCloud(options.cloud_path);
  const CameraModel camera = ReadCameraYaml(options.camera_path);
  const Lasso lasso = ReadLassoJson(options.lasso_path);

  SelectionOptions selection_options;
  selection_options.threads = options.threads;
  selection_options.organised_as_pixels = !options.project;
  const auto start = std::chrono::steady_clock::now();
  const SelectionResult result = SelectPoints(cloud, camera, lasso, selection_options);
  const double select_ms =
      std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - start).count();

  if (result.outcome == SelectionOutcome::kNoValidPoints) {
    throw InputError(options.cloud_path + ": " + result.Describe());
  }
  if (cloud.organized() && result.path == SelectionPath::kProjected && !options.project) {
    std::fprintf(
        stderr,
        "keepout select: note: the organised %zux%zu cloud is not the %dx%d camera's size; its "
        "points were projected\n",
        cloud.width, cloud.height, camera.width, camera.height);
  }
  if (result.outcome == SelectionOutcome::kNothingInside) {
    std::fprintf(stderr, "keepout select: warning: %s\n", result.Describe().c_str());
  }

  if (ext == ".txt") {
    WriteFileAtomically(options.out_path, [&](std::ostream& out) {
      std::string text;
      text.reserve(result.indices.size() * 8);
      for (std::uint32_t i : result.indices) {
        text += std::to_string(i);
        text += '\n';
      }
      out << text;
    });
  } else {
    WritePointCloud(options.out_path, ExtractPoints(cloud, result.indices));
  }

  if (options.json) {
    std::printf("{\"points\": %zu, \"valid\": %zu, \"selected\": %zu, \"select_ms\": %.4f}\n",
                result.points, result.valid, result.indices.size(), select_ms);
  } else {
    std::printf("%s in %.3f ms -> %s\n", result.Describe().c_str(), select_ms,
                options.out_path.c_str());
  }
  return 0;
}

}  // namespace keepout::apps
