#pragma once

// The keepout subcommands. keepout_main.cc parses the command line (CLI11 stays in that one
// file: it is slow to compile) and calls these; they throw InputError for bad input.

#include <string>
#include <vector>

#include "apps/keep_out_input.h"
#include <Eigen/Core>

#include "keepout/haptics/haptic_controller.h"
#include "keepout/sim/nephrectomy_trial.h"
#include "keepout/stereo/stereo_depth.h"
#include "keepout/surface/poisson.h"
#include "keepout/tracking/area_tracker.h"

namespace keepout::apps {

struct SelectOptions {
  std::string cloud_path;
  std::string camera_path;
  std::string lasso_path;
  std::string out_path;
  bool json = false;
  bool project = false;  ///< project an organised cloud instead of reading pixels off its grid
  int threads = 0;
};
int RunSelect(const SelectOptions& options);

struct ClosestOptions {
  std::string geometry_path;
  SolidSource solid;  ///< instead of geometry_path: the keep-out solid of a lasso
  std::string queries_path;
  std::string out_path;
};
int RunClosest(const ClosestOptions& options);

struct ForceOptions {
  std::string volume_path;
  SolidSource solid;  ///< instead of volume_path: the keep-out solid of a lasso
  std::string trajectory_path;
  std::string out_path;
  Eigen::Vector3d camera_origin{0, 0, 0};
  /// The loop's settings, the library's defaults (thesis eq. 3.2, DESIGN §2) unless given: --kp,
  /// --kd, --fmax, --margin(-mm), --thickness(-mm), --rate, --jaw-mm, --tool-radius-mm,
  /// --no-passivity.
  HapticConfig haptics;
};
int RunForce(const ForceOptions& options);

struct StereoOptions {
  std::string left_path, right_path, calib_path, out_path;
  std::string disparity_path, camera_out_path, picture_path;
  bool rectified = false;
  SgbmParams sgbm;  ///< the library's defaults unless given (--num-disparities, ...)
  bool json = false;
};
int RunStereo(const StereoOptions& options);
/// --calib as `keepout stereo` takes it: a stereo YAML, or LEFT.yaml,RIGHT.yaml (ROS camera_info
/// of a rectified pair). `rectified`: --rectified was given (the YAML's R must be the identity).
/// `images_rectified` says whether the images need no rectification.
StereoRig ReadCalibOption(const std::string& calib_path, bool rectified, bool* images_rectified);

struct TrackOptions {
  std::string left_dir, right_dir, calib_path, lasso_path, out_dir, truth_path;
  bool rectified = false;
  bool half_resolution = false;  ///< match each frame at half resolution (SgbmParams)
  TrackerConfig::Model model = TrackerConfig::Model::kLocalAffine;
  bool json = false;
};
int RunTrack(const TrackOptions& options);

struct ConvertCalibOptions {
  std::string hamlyn_dir, out_path;
  int width = 0, height = 0;
};
int RunConvertCalib(const ConvertCalibOptions& options);

struct CalibrateOptions {
  std::string images_dir, board, out_path;
  bool stereo = false;
};
int RunCalibrate(const CalibrateOptions& options);

struct BoardOptions {
  std::string board, out_path;
  int width_px = 2000;
};
int RunBoard(const BoardOptions& options);

enum class MeshMethod { kGrid, kPoisson };
struct ReconstructOptions {
  std::string cloud_path, out_path, camera_path;
  MeshMethod method = MeshMethod::kGrid;
  /// poisson: the library's defaults unless given (--depth, --trim-mm, --budget-ms).
  PoissonParams poisson;
  bool json = false;
};
int RunReconstruct(const ReconstructOptions& options);

struct PipelineOptions {
  std::string out_dir = "out/pipeline";
  unsigned seed = 1;
};
int RunPipeline(const PipelineOptions& options);

/// The virtual partial nephrectomy (thesis chapter 4): the scene and the endoscope.
struct SceneOptions {
  std::string kidney, tumour, arteries;  ///< organ meshes; none: the built-in scene
  double scale = 0;                      ///< metres per mesh unit (0: guess metres or mm)
  double focal_px = 700, baseline_mm = 5;
  DepthSource depth = DepthSource::kExact;  ///< the safety area's cloud
  // The anatomy's motion (TissueMotion), off by default.
  double breathing_mm = 0, breathing_hz = 0.25, deform_mm = 0, camera_hz = 30;
  /// The constrained trials' area follows the moving tissue (TrialConfig::follow).
  bool follow = false;
  int rebuild_every = 3;  ///< TrialConfig::rebuild_every_frames
  int pixel_step = 1;     ///< TrialConfig::pixel_step
};
struct DemoOptions {
  std::string out_dir = "out/demo";
  unsigned seed = 1;
  double time_limit_s = 120;  ///< per trial; shorter for a quick check
  bool reactions = true;      ///< the simulated surgeon reacts to cues
  SceneOptions scene;
};
int RunDemo(const DemoOptions& options);
struct StudyOptions {
  int participants = 10, repetitions = 3;
  std::string out_dir = "out/study";
  unsigned seed = 1;
  double time_limit_s = 120;
  int threads = 0;        ///< 0: one per core
  bool reactions = true;  ///< the simulated surgeon reacts to cues (off: the force alone differs)
  bool ablation = true;   ///< also run {force, cues} x {on, off} and report each
  SceneOptions scene;
};
int RunStudy(const StudyOptions& options);
struct FramesOptions {
  std::string out_dir = "out/frames";
  double seconds = 4;
  SceneOptions scene;
};
int RunFrames(const FramesOptions& options);
struct AnalyzeOptions {
  /// One or more trials CSVs, pooled (a person's from keepout interactive with a simulated
  /// study's, say): when their rows come from more than one source, each participant is named
  /// with its source ("person/1", "simulated/1"), so that no two are taken for one.
  std::vector<std::string> trials_paths;
  std::string out_dir;
  std::string title = "keepout study: constrained against unconstrained";
};
int RunAnalyze(const AnalyzeOptions& options);

struct ReplayCommandOptions {
  std::string bag_path, config_path, out_csv;
};
/// `keepout replay`: a recorded dVRK session through the node's logic. Runs keepout-replay
/// (ros/replay_main.cc), which the ROS 1 build puts beside this executable.
int RunReplay(const ReplayCommandOptions& options);

/// Runs a benchmark program that sits beside the keepout executable (keepout-bench-NAME).
int RunBench(const std::string& name, const std::vector<std::string>& args);
/// `keepout interactive ARGS`: runs keepout-desk, beside the keepout executable, with ARGS.
int RunInteractive(const std::vector<std::string>& args);

/// `keepout protocol`: the thesis's protocol for one participant (ProtocolPlan) as the commands
/// that run it: at a desk (keepout interactive --protocol) and at a dVRK console, one
/// task.launch per trial in the seeded order.
struct ProtocolOptions {
  std::string participant;
  unsigned seed = 1;
  std::string record_path = "trials.csv";
  std::string config_path;  ///< the task mode's config for task.launch (default: its own)
};
int RunProtocolPlan(const ProtocolOptions& options);

}  // namespace keepout::apps
