// `keepout frames`: the virtual endoscope's stereo sequence of the nephrectomy scene (moving with
// the motion options), a drawn area round the arteries, and where that area's tissue really is in
// every frame, so that `keepout track` (or a lab's own tracker) can be checked on a known motion.

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <optional>
#include <string>
#include <vector>

#include "apps/commands.h"
#include "apps/scene_task.h"
#include <opencv2/imgcodecs.hpp>

#include "keepout/camera/stereo_rig.h"
#include "keepout/common/atomic_file.h"
#include "keepout/common/contract.h"
#include "keepout/common/error.h"
#include "keepout/selection/lasso_json.h"
#include "keepout/sim/tissue_motion.h"
#include "keepout/sim/virtual_endoscope.h"

namespace keepout::apps {
namespace {

std::string Png(const cv::Mat& image) {
  std::vector<std::uint8_t> bytes;
  if (!cv::imencode(".png", image, bytes)) throw InputError("cannot encode a frame as PNG");
  return std::string(bytes.begin(), bytes.end());
}

}  // namespace

int RunFrames(const FramesOptions& options) {
  namespace fs = std::filesystem;
  RequireWithin("--seconds", options.seconds, 0.0, 600.0);
  const TissueMotion motion = MakeMotion(options.scene);
  const NephrectomyTask task = MakeTask(options.scene);
  const NephrectomyScene& scene = task.scene();
  const StereoRig& rig = task.rig();
  const MovingAnatomy anatomy(motion, scene);
  const fs::path out = options.out_dir;
  std::error_code error;
  fs::create_directories(out / "left", error);
  if (!error) fs::create_directories(out / "right", error);
  if (error) throw InputError("--out " + out.string() + ": " + error.message());

  const int frames = 1 + static_cast<int>(std::floor(options.seconds * motion.camera_hz + 1e-9));
  std::vector<Eigen::Vector3d> tissue;  // the tissue point under each vertex (NaN: none)
  std::optional<Lasso> area;            // drawn on the first frame
  std::string truth;
  for (int k = 0; k < frames; ++k) {
    const double t = k / motion.camera_hz;
    const auto [left, right] = RenderEndoscopePairAt(scene, anatomy, t, rig);
    if (k == 0) {
      area = Lasso::FromVertices(ArteryOutline(left.object, 8, 2));  // drawn 8 px round them
      for (const Eigen::Vector2d& v : area->vertices()) {
        const std::size_t i =
            static_cast<std::size_t>(v.y()) * left.cloud.width + static_cast<std::size_t>(v.x());
        tissue.push_back(left.cloud.points[i].cast<double>());
      }
    }
    char name[32];
    std::snprintf(name, sizeof name, "%04d.png", k);
    WriteFileAtomically(out / "left" / name, Png(left.colour));
    WriteFileAtomically(out / "right" / name, Png(right.colour));
    for (std::size_t i = 0; i < tissue.size(); ++i) {
      const Eigen::Vector3d x = anatomy.ToCamera(tissue[i], t);
      const double u = rig.left.fx * x.x() / x.z() + rig.left.cx;
      const double v = rig.left.fy * x.y() / x.z() + rig.left.cy;
      char row[160];
      std::snprintf(row, sizeof row, "%d,%.6f,%zu,%.4f,%.4f\n", k, t, i, u, v);
      truth += row;
    }
    if (k % 10 == 9 || k + 1 == frames) std::fprintf(stderr, "frames    %d/%d\n", k + 1, frames);
  }
  // The description of the sequence last: a folder without truth.csv was not finished.
  WriteStereoRig(out / "stereo.yaml", rig);
  WriteLassoJson(out / "lasso.json", *area);
  WriteFileAtomically(out / "truth.csv", truth);
  PrintMotion(motion);
  std::printf(
      "frames    %d stereo pairs at %.0f Hz (%.2f s) -> %s/{left,right}/NNNN.png, "
      "stereo.yaml, lasso.json (%zu vertices round the arteries), truth.csv\n",
      frames, motion.camera_hz, (frames - 1) / motion.camera_hz, out.c_str(), area->size());
  std::printf(
      "next      keepout track --left-dir %s/left --right-dir %s/right --calib "
      "%s/stereo.yaml --rectified --lasso %s/lasso.json --truth %s/truth.csv --out "
      "%s/track\n",
      out.c_str(), out.c_str(), out.c_str(), out.c_str(), out.c_str(), out.c_str());
  return 0;
}

}  // namespace keepout::apps
