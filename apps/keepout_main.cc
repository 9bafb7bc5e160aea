// keepout: the command line. One registrar per subcommand (CLI11 stays in this one file: it is
// slow to compile); each subcommand's work lives in its own file (commands.h).

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <exception>
#include <functional>
#include <memory>
#include <string>
#include <tuple>
#include <utility>
#include <vector>

#include "apps/commands.h"
#include <CLI/CLI.hpp>

#include "keepout/common/contract.h"
#include "keepout/common/error.h"
#include "keepout/common/read_limits.h"
#include "keepout/constraint/keep_out_solid.h"

namespace {

using namespace keepout;
using namespace keepout::apps;

/// A parsed subcommand: its CLI11 node, how errors name it, and what runs it.
struct Command {
  CLI::App* cli = nullptr;
  std::string name;
  std::function<int()> run;
};
using Commands = std::vector<Command>;

/// An option whose words (--method grid|poisson) become an enum once, at parsing; an unknown word
/// is CLI11's error naming the option and the choices.
template <typename Enum>
CLI::Option* AddChoice(CLI::App* cmd, const std::string& flag, Enum* value,
                       std::vector<std::pair<std::string, Enum>> choices, const std::string& help) {
  std::vector<std::string> names;
  std::string current;
  for (const auto& [name, e] : choices) {
    names.push_back(name);
    if (e == *value) current = name;
  }
  return cmd
      ->add_option_function<std::string>(
          flag,
          [value, choices = std::move(choices)](const std::string& word) {
            for (const auto& [name, e] : choices)
              if (name == word) *value = e;
          },
          help)
      ->check(CLI::IsMember(names))
      ->default_str(current);
}

/// A number that must lie in [lo, hi] (finite), checked as CLI11 parses it, so that the error
/// names the option ("--kp: must be finite and >= 0, got -1"), not the library's setting.
CLI::Validator FiniteWithin(double lo, double hi) {
  const std::string rule = hi < HUGE_VAL ? "in [" + ShowValue(lo) + ", " + ShowValue(hi) + "]"
                                         : "finite and >= " + ShowValue(lo);
  return CLI::Validator(
      [lo, hi, rule](std::string& text) -> std::string {
        double value = 0;
        if (!CLI::detail::lexical_cast(text, value)) return "not a number: " + text;
        if (std::isfinite(value) && value >= lo && value <= hi) return {};
        return "must be " + rule + ", got " + text;
      },
      rule);
}
CLI::Validator FiniteAtLeast(double lo) { return FiniteWithin(lo, HUGE_VAL); }

/// A length given in millimetres, stored in metres.
CLI::Option* AddMillimetres(CLI::App* cmd, const std::string& flag, double* metres,
                            const std::string& help) {
  return cmd
      ->add_option_function<double>(
          flag, [metres](double mm) { *metres = mm * 1e-3; }, help)
      ->default_str(ShowValue(*metres * 1e3));
}

void RegisterSelect(CLI::App& app, Commands* commands) {
  auto o = std::make_shared<SelectOptions>();
  CLI::App* cmd = app.add_subcommand(
      "select",
      "Select the points of a cloud whose projection lies inside a lasso (even-odd rule)");
  cmd->add_option("--cloud", o->cloud_path, "Point cloud (.ply or .pcd), camera frame, metres")
      ->required()
      ->check(CLI::ExistingFile);
  cmd->add_option("--camera", o->camera_path, "Camera YAML (ROS camera_info or OpenCV FileStorage)")
      ->required()
      ->check(CLI::ExistingFile);
  cmd->add_option("--lasso", o->lasso_path, "Lasso JSON: {\"vertices\": [[u, v], ...]} in pixels")
      ->required()
      ->check(CLI::ExistingFile);
  cmd->add_option("--out", o->out_path, "Output: .txt (indices, one per line) or .ply (the points)")
      ->required();
  cmd->add_flag("--json", o->json, "Print one JSON line: points, valid, selected, select_ms");
  cmd->add_flag("--project", o->project,
                "Project an organised cloud with the camera instead of using its pixel grid");
  cmd->add_option("--threads", o->threads, "Worker threads (0: all cores for large clouds)")
      ->check(CLI::NonNegativeNumber);
  commands->push_back({cmd, "keepout select", [o] { return RunSelect(*o); }});
}

// The keep-out solid from a lasso, built as the console builds it (force and closest).
void AddSolidOptions(CLI::App* cmd, SolidSource* solid, bool with_thickness) {
  cmd->add_option("--cloud", solid->cloud_path, "With --camera and --lasso: the keep-out solid")
      ->check(CLI::ExistingFile);
  cmd->add_option("--camera", solid->camera_path, "The cloud's camera (YAML)")
      ->check(CLI::ExistingFile);
  cmd->add_option("--lasso", solid->lasso_path, "The drawn area (JSON vertices, pixels)")
      ->check(CLI::ExistingFile);
  AddChoice(cmd, "--surface", &solid->surface,
            {{"points", SolidSurface::kPoints},
             {"grid", SolidSurface::kGrid},
             {"poisson", SolidSurface::kPoisson}},
            "points: the organised selection's grid; grid: the grid mesh (depth jumps left out); "
            "poisson: a screened Poisson surface; each closed the same way");
  cmd->add_option("--pixel-step", solid->pixel_step,
                  "The points surface takes every n-th pixel (n^2 times fewer triangles; the "
                  "outline follows the lasso to within n pixels)")
      ->check(CLI::Range(1, KeepOutSolidParams::kMaxPixelStep));
  cmd->add_option_function<double>(
         "--budget-ms", [solid](double ms) { solid->poisson_budget_s = ms * 1e-3; },
         "poisson: stop with an error past this time (as keepout reconstruct)")
      ->default_str(ShowValue(solid->poisson_budget_s * 1e3));
  if (with_thickness) {
    AddMillimetres(cmd, "--thickness-mm", &solid->thickness_m,
                   "How far behind the surface the keep-out solid reaches (mm)");
  }
}

void RegisterClosest(CLI::App& app, Commands* commands) {
  auto o = std::make_shared<ClosestOptions>();
  CLI::App* cmd = app.add_subcommand(
      "closest", "Exact closest points on a point set (nearest sample) or a triangle mesh");
  cmd->add_option("--geometry", o->geometry_path,
                  "Point set (.ply or .pcd) or mesh (.ply with faces)")
      ->check(CLI::ExistingFile);
  AddSolidOptions(cmd, &o->solid, true);
  cmd->add_option("--queries", o->queries_path, "CSV rows x,y,z in metres, no header")
      ->required()
      ->check(CLI::ExistingFile);
  cmd->add_option("--out", o->out_path,
                  "CSV rows cx,cy,cz,distance, one per query, in order (with --cloud/--camera/"
                  "--lasso: cx,cy,cz,distance,nx,ny,nz on the keep-out solid, distance < 0 inside)")
      ->required();
  commands->push_back({cmd, "keepout closest", [o] { return RunClosest(*o); }});
}

void RegisterForce(CLI::App& app, Commands* commands) {
  auto o = std::make_shared<ForceOptions>();
  ForceLawParams& law = o->haptics.law;
  CLI::App* cmd = app.add_subcommand(
      "force", "Feel a tool trajectory offline: the haptic loop's code in simulated time");
  cmd->add_option("--volume", o->volume_path,
                  "Selected points (.ply or .pcd; normals estimated if absent), or a .ply mesh")
      ->check(CLI::ExistingFile);
  AddSolidOptions(cmd, &o->solid, false);
  AddMillimetres(cmd, "--thickness-mm", &law.thickness_m,
                 "How far behind the surface the keep-out solid reaches (mm)")
      ->check(FiniteAtLeast(0));
  AddMillimetres(cmd, "--margin-mm", &law.margin_m, "Grow the solid outwards by this (mm)")
      ->check(FiniteAtLeast(0));
  AddMillimetres(cmd, "--jaw-mm", &o->haptics.tool.jaw_length_m,
                 "The jaws, from the tip towards the wrist, kept out as a segment (mm)")
      ->check(FiniteWithin(0, 64));
  AddMillimetres(cmd, "--tool-radius-mm", &o->haptics.tool.radius_m,
                 "The instrument's radius: the capsule kept out (mm)")
      ->check(FiniteWithin(0, 20));
  cmd->add_option("--trajectory", o->trajectory_path,
                  "CSV rows t,x,y,z (s, m) or t,x,y,z,ax,ay,az (the jaw axis, tip towards the "
                  "wrist), no header; nan or inf = bad pose")
      ->required()
      ->check(CLI::ExistingFile);
  cmd->add_option("--out", o->out_path, "CSV rows t,fx,fy,fz,d, one per loop tick")->required();
  cmd->add_option_function<std::vector<double>>(
         "--camera-origin",
         [o](const std::vector<double>& v) {
           o->camera_origin = {v[0], v[1], v[2]};
         },
         "Normals face this point: x,y,z (m)")
      ->delimiter(',')
      ->expected(3);
  for (const auto& [flag, value, help] :
       {std::tuple{"--kp", &law.kp_N_per_m, "Stiffness (N/m)"},
        {"--kd", &law.kd_Ns_per_m, "Damping (N s/m)"},
        {"--fmax", &law.f_max_N, "Force limit (N)"},
        {"--margin", &law.margin_m, "Wall in front of the surface (m)"},
        {"--thickness", &law.thickness_m, "Volume behind the surface (m)"}}) {
    cmd->add_option(flag, *value, help)->capture_default_str()->check(FiniteAtLeast(0));
  }
  cmd->add_option("--rate", o->haptics.rate_hz, "Loop rate (Hz)")
      ->capture_default_str()
      ->check(FiniteWithin(10, 20000));
  cmd->add_flag("!--no-passivity", o->haptics.passivity.enabled,
                "Turn the passivity observer/controller off (the plain law)");
  commands->push_back({cmd, "keepout force", [o] { return RunForce(*o); }});
}

void RegisterStereo(CLI::App& app, Commands* commands) {
  auto o = std::make_shared<StereoOptions>();
  SgbmParams& sgbm = o->sgbm;
  CLI::App* cmd = app.add_subcommand(
      "stereo", "A stereo pair to an organised cloud (left rectified camera frame, metres)");
  cmd->add_option("--left", o->left_path, "Left image (any format OpenCV reads)")
      ->required()
      ->check(CLI::ExistingFile);
  cmd->add_option("--right", o->right_path, "Right image")->required()->check(CLI::ExistingFile);
  cmd->add_option("--calib", o->calib_path,
                  "Stereo YAML (OpenCV FileStorage: K1 D1 K2 D2 R T), or LEFT.yaml,RIGHT.yaml "
                  "(ROS camera_info of a rectified pair)")
      ->required();
  cmd->add_option("--out", o->out_path, "Organised cloud: .ply or .pcd")->required();
  cmd->add_flag("--rectified", o->rectified,
                "The pair is already rectified (K1 is the rectified camera)");
  cmd->add_option("--disparity", o->disparity_path,
                  "16-bit PNG, disparity x 256, 0 = invalid (KITTI)");
  cmd->add_option("--camera-out", o->camera_out_path,
                  "The left rectified camera as ROS camera_info YAML (R1 as rectification)");
  cmd->add_option("--picture", o->picture_path, "PNG: the rectified left image beside the depth");
  cmd->add_option("--min-disparity", sgbm.min_disparity, "SGBM minimum disparity (px)")
      ->capture_default_str();
  cmd->add_option("--num-disparities", sgbm.num_disparities,
                  "SGBM disparity range (px, a multiple of 16)")
      ->capture_default_str();
  cmd->add_option("--block-size", sgbm.block_size, "SGBM block size (odd, 1-11)")
      ->capture_default_str();
  cmd->add_option("--uniqueness", sgbm.uniqueness_percent, "SGBM uniqueness margin (%)")
      ->capture_default_str();
  cmd->add_option("--speckle-window", sgbm.speckle_window, "Speckle filter window (0: off)")
      ->capture_default_str();
  cmd->add_option("--min-depth", sgbm.min_depth_m, "Nearer is not tissue: NaN (m)")
      ->capture_default_str();
  cmd->add_option("--max-depth", sgbm.max_depth_m, "Farther is not tissue: NaN (m)")
      ->capture_default_str();
  cmd->add_flag("--half-resolution", sgbm.half_resolution,
                "Match at half resolution (about 3x faster; the cloud stays full size; about "
                "twice the depth error)");
  cmd->add_flag("--json", o->json, "Print one JSON line: width, height, valid, stereo_ms");
  commands->push_back({cmd, "keepout stereo", [o] { return RunStereo(*o); }});
}

void RegisterTrack(CLI::App& app, Commands* commands) {
  auto o = std::make_shared<TrackOptions>();
  CLI::App* cmd = app.add_subcommand(
      "track",
      "Follow a drawn area through a recorded stereo sequence: each frame's area and the cloud's "
      "points inside it");
  cmd->add_option("--left-dir", o->left_dir, "Left images (read in name order)")->required();
  cmd->add_option("--right-dir", o->right_dir, "Right images, as many")->required();
  cmd->add_option("--calib", o->calib_path,
                  "Stereo YAML, or LEFT.yaml,RIGHT.yaml (ROS camera_info of a rectified pair)")
      ->required();
  cmd->add_flag("--rectified", o->rectified,
                "The pairs are already rectified (K1 is the rectified camera)");
  cmd->add_flag("--half-resolution", o->half_resolution,
                "Match each pair at half resolution (about 3x faster, about twice the depth "
                "error)");
  cmd->add_option("--lasso", o->lasso_path,
                  "The area, drawn on the first frame (JSON vertices, left rectified pixels)")
      ->required()
      ->check(CLI::ExistingFile);
  cmd->add_option("--out", o->out_dir, "Output folder")->required();
  cmd->add_option("--truth", o->truth_path,
                  "CSV rows frame,t_s,vertex,u,v (keepout frames): report the lasso's error")
      ->check(CLI::ExistingFile);
  AddChoice(cmd, "--model", &o->model,
            {{"local", TrackerConfig::Model::kLocalAffine},
             {"affine", TrackerConfig::Model::kAffine},
             {"similarity", TrackerConfig::Model::kSimilarity}},
            "How the lasso follows the features: local (an affine fit near each vertex), affine "
            "or similarity (one for the whole area)");
  cmd->add_flag("--json", o->json,
                "Print one JSON line: frames, tracked, vertex_error_p95_px, vertex_error_max_px");
  commands->push_back({cmd, "keepout track", [o] { return RunTrack(*o); }});
}

void RegisterConvertCalib(CLI::App& app, Commands* commands) {
  auto o = std::make_shared<ConvertCalibOptions>();
  CLI::App* cmd = app.add_subcommand(
      "convert-calib",
      "Hamlyn plain-text calibration (intrinsics, distortion, l2r in mm) to stereo YAML");
  cmd->add_option("--hamlyn", o->hamlyn_dir, "Folder with calib.*.txt and calib.l2r.4x4")
      ->required()
      ->check(CLI::ExistingDirectory);
  cmd->add_option("--width", o->width, "Image width (px)")->required();
  cmd->add_option("--height", o->height, "Image height (px)")->required();
  cmd->add_option("--out", o->out_path, "Stereo YAML to write")->required();
  commands->push_back({cmd, "keepout convert-calib", [o] { return RunConvertCalib(*o); }});
}

void RegisterCalibrate(CLI::App& app, Commands* commands) {
  auto o = std::make_shared<CalibrateOptions>();
  CLI::App* cmd = app.add_subcommand(
      "calibrate", "ChArUco calibration from board images: one camera, or a stereo pair");
  cmd->add_option("--images", o->images_dir,
                  "Folder of board images (with --stereo: its left/ and right/ subfolders)")
      ->required();
  cmd->add_option("--board", o->board,
                  "SX,SY,SQUARE_M,MARKER_M,DICT, e.g. 9,7,0.003,0.0022,DICT_4X4_50")
      ->required();
  cmd->add_option("--out", o->out_path,
                  "ROS camera_info YAML (with --stereo: the stereo YAML, plus _left/_right ROS "
                  "files beside it)")
      ->required();
  cmd->add_flag("--stereo", o->stereo, "Calibrate a stereo pair");
  commands->push_back({cmd, "keepout calibrate", [o] { return RunCalibrate(*o); }});
}

void RegisterBoard(CLI::App& app, Commands* commands) {
  auto o = std::make_shared<BoardOptions>();
  CLI::App* cmd = app.add_subcommand("board", "Write a ChArUco board to print, as PNG");
  cmd->add_option("--board", o->board, "SX,SY,SQUARE_M,MARKER_M,DICT")->required();
  cmd->add_option("--out", o->out_path, "PNG to write")->required();
  cmd->add_option("--width-px", o->width_px, "Image width in pixels")->capture_default_str();
  commands->push_back({cmd, "keepout board", [o] { return RunBoard(*o); }});
}

void RegisterReconstruct(CLI::App& app, Commands* commands) {
  auto o = std::make_shared<ReconstructOptions>();
  PoissonParams& poisson = o->poisson;
  CLI::App* cmd = app.add_subcommand(
      "reconstruct",
      "A cloud to a triangle mesh (PLY, OBJ or STL): along its pixel grid, or screened Poisson");
  cmd->add_option("--cloud", o->cloud_path, "Point cloud (.ply or .pcd)")
      ->required()
      ->check(CLI::ExistingFile);
  AddChoice(cmd, "--method", &o->method,
            {{"grid", MeshMethod::kGrid}, {"poisson", MeshMethod::kPoisson}},
            "grid (an organised cloud's pixel grid) or poisson (any cloud; normals from the "
            "cloud, or estimated and turned towards the camera)");
  cmd->add_option("--depth", poisson.depth,
                  "poisson: 2^N grid cells along the longest side of the points' box (4 to 10)")
      ->capture_default_str();
  AddMillimetres(cmd, "--trim-mm", &poisson.trim_distance_m,
                 "poisson: remove faces farther than this from the points, so that a single "
                 "view stays open (0: keep the closed surface)");
  cmd->add_option_function<double>(
         "--budget-ms", [o](double ms) { o->poisson.time_budget_s = ms * 1e-3; },
         "poisson: stop with an error past this time")
      ->default_str(ShowValue(poisson.time_budget_s * 1e3));
  cmd->add_option("--out", o->out_path, "Mesh: .ply, .obj or .stl")->required();
  cmd->add_option("--camera", o->camera_path,
                  "Camera YAML: puts an unorganised cloud (a selection) on its pixel grid")
      ->check(CLI::ExistingFile);
  cmd->add_flag("--json", o->json, "Print one JSON line: points, vertices, faces, reconstruct_ms");
  commands->push_back({cmd, "keepout reconstruct", [o] { return RunReconstruct(*o); }});
}

void AddSceneOptions(CLI::App* cmd, SceneOptions* scene) {
  cmd->add_option("--kidney", scene->kidney,
                  "Kidney mesh (OBJ, STL, PLY, VTK) instead of the built-in scene")
      ->check(CLI::ExistingFile);
  cmd->add_option("--tumour", scene->tumour, "Tumour mesh (default: a sphere on the kidney)")
      ->check(CLI::ExistingFile);
  cmd->add_option("--arteries", scene->arteries,
                  "Artery mesh (default: two laid around the tumour)")
      ->check(CLI::ExistingFile);
  cmd->add_option("--scale", scene->scale, "Metres per mesh unit (0: guess metres or mm)")
      ->capture_default_str();
  cmd->add_option("--focal-px", scene->focal_px, "Endoscope focal length")->capture_default_str();
  cmd->add_option("--baseline-mm", scene->baseline_mm, "Endoscope baseline")->capture_default_str();
  AddChoice(cmd, "--depth", &scene->depth,
            {{"exact", DepthSource::kExact}, {"stereo", DepthSource::kStereo}},
            "The safety area's cloud: exact, or stereo (SGBM on the rendered pair)");
  cmd->add_option("--breathing-mm", scene->breathing_mm,
                  "Breathing: the anatomy's peak-to-peak excursion along the task plane (0: still)")
      ->capture_default_str();
  cmd->add_option("--breathing-hz", scene->breathing_hz, "Breaths a second (Lujan's waveform)")
      ->capture_default_str();
  cmd->add_option("--deform-mm", scene->deform_mm,
                  "A smooth bulge at the task site, with the breathing's phase (0: none)")
      ->capture_default_str();
  cmd->add_option("--camera-hz", scene->camera_hz, "The endoscope's frame rate")
      ->capture_default_str();
  cmd->add_flag("--follow", scene->follow,
                "With moving tissue, the constrained trials' area follows it (the live console's "
                "tracker, rigid move and rebuilds on each frame); without, it stays where it was "
                "drawn");
  cmd->add_option("--rebuild-every", scene->rebuild_every,
                  "While following: rebuild the area from every Nth frame (0: the rigid moves "
                  "alone)")
      ->capture_default_str();
  cmd->add_option("--pixel-step", scene->pixel_step,
                  "The constrained trials' keep-out solid on every Nth pixel (1: every pixel)")
      ->capture_default_str();
}

void AddReactions(CLI::App* cmd, bool* reactions, const std::string& help) {
  AddChoice(cmd, "--reactions", reactions, {{"on", true}, {"off", false}}, help);
}

void RegisterDemo(CLI::App& app, Commands* commands) {
  auto o = std::make_shared<DemoOptions>();
  CLI::App* cmd = app.add_subcommand(
      "demo",
      "The main job: the virtual partial nephrectomy, one unconstrained and one constrained "
      "trial by a simulated surgeon, with the metrics table and the AR overlays");
  cmd->add_option("--out", o->out_dir, "Output folder")->capture_default_str();
  cmd->add_option("--seed", o->seed, "Participant and noise seed")->capture_default_str();
  cmd->add_option("--time-limit", o->time_limit_s, "Seconds of simulated time per trial")
      ->capture_default_str();
  AddReactions(cmd, &o->reactions,
               "on: the simulated surgeon reacts to cues; off: never, so only the force keeps the "
               "tool out");
  AddSceneOptions(cmd, &o->scene);
  commands->push_back({cmd, "keepout demo", [o] { return RunDemo(*o); }});
}

void RegisterStudy(CLI::App& app, Commands* commands) {
  auto o = std::make_shared<StudyOptions>();
  CLI::App* cmd = app.add_subcommand(
      "study",
      "The thesis's user study in simulation: participants x repetitions x both modalities, "
      "then `analyze` on the trials");
  cmd->add_option("--participants", o->participants)->capture_default_str();
  cmd->add_option("--repetitions", o->repetitions)->capture_default_str();
  cmd->add_option("--out", o->out_dir, "Output folder")->capture_default_str();
  cmd->add_option("--seed", o->seed, "Participants' skills and noise")->capture_default_str();
  cmd->add_option("--time-limit", o->time_limit_s, "Seconds of simulated time per trial")
      ->capture_default_str();
  cmd->add_option("--threads", o->threads, "Trials in parallel (0: one per core)")
      ->capture_default_str();
  AddReactions(cmd, &o->reactions,
               "on: the simulated surgeon reacts to cues (collisions, the bar, the force); off: "
               "never, so the force on the master is the only difference between the modalities");
  cmd->add_flag("!--no-ablation", o->ablation,
                "Skip the ablation ({force, cues} x {on, off}: 3 more protocols)");
  AddSceneOptions(cmd, &o->scene);
  commands->push_back({cmd, "keepout study", [o] { return RunStudy(*o); }});
}

void RegisterFrames(CLI::App& app, Commands* commands) {
  auto o = std::make_shared<FramesOptions>();
  CLI::App* cmd = app.add_subcommand(
      "frames",
      "The virtual endoscope's stereo sequence of the (moving) scene, an area round the "
      "arteries and its ground truth, for keepout track");
  cmd->add_option("--out", o->out_dir, "Output folder")->capture_default_str();
  cmd->add_option("--seconds", o->seconds, "Length of the sequence")->capture_default_str();
  AddSceneOptions(cmd, &o->scene);
  commands->push_back({cmd, "keepout frames", [o] { return RunFrames(*o); }});
}

void RegisterAnalyze(CLI::App& app, Commands* commands) {
  auto o = std::make_shared<AnalyzeOptions>();
  CLI::App* cmd = app.add_subcommand(
      "analyze",
      "Thesis Tables 4.1-4.2 from trials CSVs (simulated, recorded, or both pooled): medians, "
      "rank-sum and "
      "Lilliefors tests, report.md, summary.json, box plots");
  cmd->add_option("--trials", o->trials_paths,
                  "trials.csv; several are pooled (people's and simulated participants')")
      ->required()
      ->check(CLI::ExistingFile);
  cmd->add_option("--out", o->out_dir, "Output folder")->required();
  cmd->add_option("--title", o->title, "The report's title")->capture_default_str();
  commands->push_back({cmd, "keepout analyze", [o] { return RunAnalyze(*o); }});
}

void RegisterReplay(CLI::App& app, Commands* commands) {
  auto o = std::make_shared<ReplayCommandOptions>();
  CLI::App* cmd = app.add_subcommand(
      "replay",
      "A recorded dVRK session (rosbag) through keepout_node's own logic, offline: the wrench "
      "at every haptic tick, as CSV (needs the ROS 1 build)");
  cmd->add_option("--bag", o->bag_path, "The recorded .bag")->required()->check(CLI::ExistingFile);
  cmd->add_option("--config", o->config_path,
                  "The node's YAML config for that session (default: built-in defaults)")
      ->check(CLI::ExistingFile);
  cmd->add_option("--out", o->out_csv, "Output CSV, one row per tick")->required();
  commands->push_back({cmd, "keepout replay", [o] { return RunReplay(*o); }});
}

void RegisterPipeline(CLI::App& app, Commands* commands) {
  auto o = std::make_shared<PipelineOptions>();
  CLI::App* cmd = app.add_subcommand(
      "pipeline",
      "The pipeline with timings on a synthetic tissue surface: draw with a simulated master, "
      "select (against PNPOLY), build point-set, grid and Poisson volumes, probe them");
  cmd->add_option("--out", o->out_dir, "Output folder")->capture_default_str();
  cmd->add_option("--seed", o->seed, "Scene and hand seed")->capture_default_str();
  commands->push_back({cmd, "keepout pipeline", [o] { return RunPipeline(*o); }});
}

void RegisterProtocol(CLI::App& app, Commands* commands) {
  auto o = std::make_shared<ProtocolOptions>();
  CLI::App* cmd = app.add_subcommand(
      "protocol",
      "A participant's protocol (training, then 3 + 3 trials in a seeded random order) as the "
      "commands that run it: at a desk, and at a dVRK console in keepout_node's task mode");
  cmd->add_option("--participant", o->participant, "The participant's name or number")->required();
  cmd->add_option("--seed", o->seed, "The order's seed (one per participant)")
      ->capture_default_str();
  cmd->add_option("--record", o->record_path, "The trials CSV the rows go to")
      ->capture_default_str();
  cmd->add_option("--config", o->config_path,
                  "The task mode's config for task.launch (default: its config/task.yaml)")
      ->check(CLI::ExistingFile);
  commands->push_back({cmd, "keepout protocol", [o] { return RunProtocolPlan(*o); }});
}

// `keepout interactive [ARGS]`: keepout-desk, beside this program, takes ARGS as they are.
void RegisterInteractive(CLI::App& app, Commands* commands) {
  CLI::App* cmd = app.add_subcommand(
      "interactive",
      "The virtual partial nephrectomy done by a person in a window, the mouse as the master; "
      "each finished trial appends a row for `analyze`");
  cmd->set_help_flag();  // --help is keepout-desk's: it lists the options
  cmd->allow_extras();
  cmd->prefix_command();
  commands->push_back(
      {cmd, "keepout interactive", [cmd] { return RunInteractive(cmd->remaining()); }});
}

// `keepout bench NAME [ARGS]`: the benchmark programs beside this one take ARGS as they are.
void RegisterBench(CLI::App& app, Commands* commands) {
  CLI::App* bench =
      app.add_subcommand("bench", "Benchmarks: keepout against the thesis's baselines");
  bench->require_subcommand(1);
  const std::pair<const char*, const char*> programs[] = {
      {"selection",
       "PNPOLY vs keepout selection (thesis Table 3.1 sizes, 640x480 to 1.31 M points)"},
      {"closest",
       "keepout k-d tree and BVH vs VTK's locators (10 k to 1 M points, 100 k triangles)"},
      {"haptics",
       "The real 1 kHz loop on a 640x480 volume with a moving tool, and draw-to-feel vs the thesis "
       "path ([--seconds N] [--load P] [--pose-rate HZ] [--repeats R])"},
      {"stereo", "The depth pipeline vs plain OpenCV SGBM, 640x480 and 720x576 ([--frames N])"},
      {"surface",
       "keepout's Poisson vs PCL's (Table 3.2 sizes to 100 k points, bunny, kidney) and the grid "
       "mesh vs PCL's OrganizedFastMesh ([--repeats N] [--quick])"},
      {"ros",
       "keepout_node's pose-in to wrench-out latency at 1 kHz vs a bare roscpp echo, on a private "
       "rosmaster ([--seconds S])"},
  };
  for (const auto& [name, help] : programs) {
    CLI::App* cmd = bench->add_subcommand(name, help);
    cmd->allow_extras();
    cmd->prefix_command();
    commands->push_back(
        {cmd, std::string("keepout bench ") + name,
         [cmd, name = std::string(name)] { return RunBench(name, cmd->remaining()); }});
  }
}

int Main(int argc, char** argv) {
  CLI::App app{
      "keepout: safety volumes drawn on the endoscope image, for robot-assisted surgery.\n"
      "Draw an area with the master arm, select the 3D points inside it, keep the tool out."};
  app.require_subcommand(1);
  ReadLimits limits = GetReadLimits();
  app.add_option("--max-points", limits.max_points,
                 "Most points (or mesh vertices) a file may declare (default 50000000)")
      ->check(CLI::PositiveNumber);
  app.add_option("--max-faces", limits.max_faces,
                 "Most triangles a mesh file may declare (default 100000000)")
      ->check(CLI::PositiveNumber);

  Commands commands;
  for (auto* registrar :
       {RegisterSelect, RegisterClosest, RegisterForce, RegisterStereo, RegisterTrack,
        RegisterConvertCalib, RegisterCalibrate, RegisterBoard, RegisterReconstruct, RegisterDemo,
        RegisterStudy, RegisterFrames, RegisterAnalyze, RegisterReplay, RegisterInteractive,
        RegisterProtocol, RegisterPipeline, RegisterBench}) {
    registrar(app, &commands);
  }

  try {
    app.parse(argc, argv);
  } catch (const CLI::ParseError& e) {
    if (e.get_exit_code() == 0) return app.exit(e);  // --help
    std::fprintf(stderr, "keepout: %s (see keepout --help)\n", e.what());
    return 2;
  }

  SetReadLimits(limits);
  const auto parsed = std::find_if(commands.begin(), commands.end(),
                                   [](const Command& c) { return c.cli->parsed(); });
  if (parsed == commands.end()) return 2;  // require_subcommand has already said so
  try {
    return parsed->run();
  } catch (const InputError& e) {
    // One line on stderr, whatever a library put in the message.
    std::string message = e.what();
    std::replace(message.begin(), message.end(), '\n', ' ');
    std::fprintf(stderr, "%s: error: %s\n", parsed->name.c_str(), message.c_str());
    return 2;
  } catch (const std::exception& e) {
    std::fprintf(stderr, "%s: internal error: %s\n", parsed->name.c_str(), e.what());
    return 1;
  }
}

}  // namespace

int main(int argc, char** argv) {
  try {
    return Main(argc, argv);
  } catch (const std::exception& e) {
    std::fprintf(stderr, "keepout: internal error: %s\n", e.what());
  } catch (...) {
    std::fprintf(stderr, "keepout: internal error\n");
  }
  return 1;
}
