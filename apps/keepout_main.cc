// keepout: the command line. Each subcommand lives in its own file; see commands.h.

#include <algorithm>
#include <cstdio>
#include <exception>
#include <string>

#include "apps/commands.h"
#include <CLI/CLI.hpp>

#include "keepout/common/error.h"
#include "keepout/common/read_limits.h"

namespace {

int Main(int argc, char** argv) {
  using namespace keepout::apps;
  CLI::App app{
      "keepout: safety volumes drawn on the endoscope image, for robot-assisted surgery.\n"
      "Draw an area with the master arm, select the 3D points inside it, keep the tool out."};
  app.require_subcommand(1);
  std::string active = "keepout";
  keepout::ReadLimits limits = keepout::GetReadLimits();
  app.add_option("--max-points", limits.max_points,
                 "Most points (or mesh vertices) a file may declare (default 50000000)")
      ->check(CLI::PositiveNumber);
  app.add_option("--max-faces", limits.max_faces,
                 "Most triangles a mesh file may declare (default 100000000)")
      ->check(CLI::PositiveNumber);

  SelectOptions select;
  CLI::App* select_cmd = app.add_subcommand(
      "select",
      "Select the points of a cloud whose projection lies inside a lasso (even-odd rule)");
  select_cmd
      ->add_option("--cloud", select.cloud_path, "Point cloud (.ply or .pcd), camera frame, metres")
      ->required()
      ->check(CLI::ExistingFile);
  select_cmd
      ->add_option("--camera", select.camera_path,
                   "Camera YAML (ROS camera_info or OpenCV FileStorage)")
      ->required()
      ->check(CLI::ExistingFile);
  select_cmd
      ->add_option("--lasso", select.lasso_path,
                   "Lasso JSON: {\"vertices\": [[u, v], ...]} in pixels")
      ->required()
      ->check(CLI::ExistingFile);
  select_cmd
      ->add_option("--out", select.out_path,
                   "Output: .txt (indices, one per line) or .ply (the points)")
      ->required();
  select_cmd->add_flag("--json", select.json,
                       "Print one JSON line: points, valid, selected, select_ms");
  select_cmd->add_flag(
      "--project", select.project,
      "Project an organised cloud with the camera instead of using its pixel grid");
  select_cmd
      ->add_option("--threads", select.threads, "Worker threads (0: all cores for large clouds)")
      ->check(CLI::NonNegativeNumber);

  // The keep-out solid from a lasso, built as the console builds it (force and closest).
  auto add_solid_options = [](CLI::App* cmd, SolidSource* solid, bool with_thickness) {
    cmd->add_option("--cloud", solid->cloud_path, "With --camera and --lasso: the keep-out solid")
        ->check(CLI::ExistingFile);
    cmd->add_option("--camera", solid->camera_path, "The cloud's camera (YAML)")
        ->check(CLI::ExistingFile);
    cmd->add_option("--lasso", solid->lasso_path, "The drawn area (JSON vertices, pixels)")
        ->check(CLI::ExistingFile);
    cmd->add_option("--surface", solid->surface,
                    "points: the organised selection's grid; grid: the grid mesh (depth jumps "
                    "left out); poisson: a screened Poisson surface; each closed the same way")
        ->check(CLI::IsMember({"points", "grid", "poisson"}))
        ->capture_default_str();
    if (with_thickness) {
      cmd->add_option_function<double>(
             "--thickness-mm", [solid](double mm) { solid->thickness_m = mm * 1e-3; },
             "How far behind the surface the keep-out solid reaches (mm)")
          ->default_str("20");
    }
  };

  ClosestOptions closest;
  CLI::App* closest_cmd = app.add_subcommand(
      "closest", "Exact closest points on a point set (nearest sample) or a triangle mesh");
  closest_cmd
      ->add_option("--geometry", closest.geometry_path,
                   "Point set (.ply or .pcd) or mesh (.ply with faces)")
      ->check(CLI::ExistingFile);
  add_solid_options(closest_cmd, &closest.solid, true);
  closest_cmd->add_option("--queries", closest.queries_path, "CSV rows x,y,z in metres, no header")
      ->required()
      ->check(CLI::ExistingFile);
  closest_cmd
      ->add_option("--out", closest.out_path,
                   "CSV rows cx,cy,cz,distance, one per query, in order (with --cloud/--camera/"
                   "--lasso: cx,cy,cz,distance,nx,ny,nz on the keep-out solid, distance < 0 inside)")
      ->required();

  ForceOptions force;
  std::vector<double> camera_origin;
  CLI::App* force_cmd = app.add_subcommand(
      "force", "Feel a tool trajectory offline: the haptic loop's code in simulated time");
  force_cmd
      ->add_option("--volume", force.volume_path,
                   "Selected points (.ply or .pcd; normals estimated if absent), or a .ply mesh")
      ->check(CLI::ExistingFile);
  add_solid_options(force_cmd, &force.solid, false);
  force_cmd
      ->add_option_function<double>(
          "--thickness-mm", [&force](double mm) { force.thickness = mm * 1e-3; },
          "How far behind the surface the keep-out solid reaches (mm)")
      ->default_str("20");
  force_cmd
      ->add_option_function<double>(
          "--margin-mm", [&force](double mm) { force.margin = mm * 1e-3; },
          "Grow the solid outwards by this (mm)")
      ->default_str("0");
  force_cmd
      ->add_option_function<double>(
          "--jaw-mm", [&force](double mm) { force.jaw_m = mm * 1e-3; },
          "The jaws, from the tip towards the wrist, kept out as a segment (mm)")
      ->default_str("10");
  force_cmd
      ->add_option_function<double>(
          "--tool-radius-mm", [&force](double mm) { force.tool_radius_m = mm * 1e-3; },
          "The instrument's radius: the capsule kept out (mm)")
      ->default_str("0");
  force_cmd
      ->add_option("--trajectory", force.trajectory_path,
                   "CSV rows t,x,y,z (s, m) or t,x,y,z,ax,ay,az (the jaw axis, tip towards the "
                   "wrist), no header; nan or inf = bad pose")
      ->required()
      ->check(CLI::ExistingFile);
  force_cmd->add_option("--out", force.out_path, "CSV rows t,fx,fy,fz,d, one per loop tick")
      ->required();
  force_cmd->add_option("--camera-origin", camera_origin, "Normals face this point: x,y,z (m)")
      ->delimiter(',')
      ->expected(3);
  force_cmd->add_option("--kp", force.kp, "Stiffness (N/m)")->capture_default_str();
  force_cmd->add_option("--kd", force.kd, "Damping (N s/m)")->capture_default_str();
  force_cmd->add_option("--fmax", force.f_max, "Force limit (N)")->capture_default_str();
  force_cmd->add_option("--margin", force.margin, "Wall in front of the surface (m)")
      ->capture_default_str();
  force_cmd->add_option("--thickness", force.thickness, "Volume behind the surface (m)")
      ->capture_default_str();
  force_cmd->add_option("--rate", force.rate_hz, "Loop rate (Hz)")->capture_default_str();
  force_cmd->add_flag("!--no-passivity", force.passivity,
                      "Turn the passivity observer/controller off (the plain law)");

  StereoOptions stereo;
  CLI::App* stereo_cmd = app.add_subcommand(
      "stereo", "A stereo pair to an organised cloud (left rectified camera frame, metres)");
  stereo_cmd->add_option("--left", stereo.left_path, "Left image (any format OpenCV reads)")
      ->required()
      ->check(CLI::ExistingFile);
  stereo_cmd->add_option("--right", stereo.right_path, "Right image")
      ->required()
      ->check(CLI::ExistingFile);
  stereo_cmd
      ->add_option("--calib", stereo.calib_path,
                   "Stereo YAML (OpenCV FileStorage: K1 D1 K2 D2 R T), or LEFT.yaml,RIGHT.yaml "
                   "(ROS camera_info of a rectified pair)")
      ->required();
  stereo_cmd->add_option("--out", stereo.out_path, "Organised cloud: .ply or .pcd")->required();
  stereo_cmd->add_flag("--rectified", stereo.rectified,
                       "The pair is already rectified (K1 is the rectified camera)");
  stereo_cmd->add_option("--disparity", stereo.disparity_path,
                         "16-bit PNG, disparity x 256, 0 = invalid (KITTI)");
  stereo_cmd->add_option("--camera-out", stereo.camera_out_path,
                         "The left rectified camera as ROS camera_info YAML (R1 as rectification)");
  stereo_cmd->add_option("--picture", stereo.picture_path,
                         "PNG: the rectified left image beside the depth");
  stereo_cmd->add_option("--min-disparity", stereo.min_disparity, "SGBM minimum disparity (px)")
      ->capture_default_str();
  stereo_cmd
      ->add_option("--num-disparities", stereo.num_disparities,
                   "SGBM disparity range (px, a multiple of 16)")
      ->capture_default_str();
  stereo_cmd->add_option("--block-size", stereo.block_size, "SGBM block size (odd, 1-11)")
      ->capture_default_str();
  stereo_cmd->add_option("--uniqueness", stereo.uniqueness, "SGBM uniqueness margin (%)")
      ->capture_default_str();
  stereo_cmd
      ->add_option("--speckle-window", stereo.speckle_window, "Speckle filter window (0: off)")
      ->capture_default_str();
  stereo_cmd->add_option("--min-depth", stereo.min_depth, "Nearer is not tissue: NaN (m)")
      ->capture_default_str();
  stereo_cmd->add_option("--max-depth", stereo.max_depth, "Farther is not tissue: NaN (m)")
      ->capture_default_str();
  stereo_cmd->add_flag("--json", stereo.json,
                       "Print one JSON line: width, height, valid, stereo_ms");

  ConvertCalibOptions convert;
  CLI::App* convert_cmd = app.add_subcommand(
      "convert-calib",
      "Hamlyn plain-text calibration (intrinsics, distortion, l2r in mm) to stereo YAML");
  convert_cmd
      ->add_option("--hamlyn", convert.hamlyn_dir, "Folder with calib.*.txt and calib.l2r.4x4")
      ->required()
      ->check(CLI::ExistingDirectory);
  convert_cmd->add_option("--width", convert.width, "Image width (px)")->required();
  convert_cmd->add_option("--height", convert.height, "Image height (px)")->required();
  convert_cmd->add_option("--out", convert.out_path, "Stereo YAML to write")->required();

  CalibrateOptions calibrate;
  CLI::App* calibrate_cmd = app.add_subcommand(
      "calibrate", "ChArUco calibration from board images: one camera, or a stereo pair");
  calibrate_cmd
      ->add_option("--images", calibrate.images_dir,
                   "Folder of board images (with --stereo: its left/ and right/ subfolders)")
      ->required();
  calibrate_cmd
      ->add_option("--board", calibrate.board,
                   "SX,SY,SQUARE_M,MARKER_M,DICT, e.g. 9,7,0.003,0.0022,DICT_4X4_50")
      ->required();
  calibrate_cmd
      ->add_option("--out", calibrate.out_path,
                   "ROS camera_info YAML (with --stereo: the stereo YAML, plus _left/_right ROS "
                   "files beside it)")
      ->required();
  calibrate_cmd->add_flag("--stereo", calibrate.stereo, "Calibrate a stereo pair");

  BoardOptions board;
  CLI::App* board_cmd = app.add_subcommand("board", "Write a ChArUco board to print, as PNG");
  board_cmd->add_option("--board", board.board, "SX,SY,SQUARE_M,MARKER_M,DICT")->required();
  board_cmd->add_option("--out", board.out_path, "PNG to write")->required();
  board_cmd->add_option("--width-px", board.width_px, "Image width in pixels")
      ->capture_default_str();

  ReconstructOptions reconstruct;
  CLI::App* reconstruct_cmd = app.add_subcommand(
      "reconstruct",
      "A cloud to a triangle mesh (PLY, OBJ or STL): along its pixel grid, or screened Poisson");
  reconstruct_cmd->add_option("--cloud", reconstruct.cloud_path, "Point cloud (.ply or .pcd)")
      ->required()
      ->check(CLI::ExistingFile);
  reconstruct_cmd
      ->add_option("--method", reconstruct.method,
                   "grid (an organised cloud's pixel grid) or poisson (any cloud; normals from the "
                   "cloud, or estimated and turned towards the camera)")
      ->check(CLI::IsMember({"grid", "poisson"}))
      ->capture_default_str();
  reconstruct_cmd
      ->add_option("--depth", reconstruct.depth,
                   "poisson: 2^N grid cells along the longest side of the points' box (4 to 10)")
      ->capture_default_str();
  reconstruct_cmd
      ->add_option("--trim-mm", reconstruct.trim_mm,
                   "poisson: remove faces farther than this from the points, so that a single "
                   "view stays open (0: keep the closed surface)")
      ->capture_default_str();
  reconstruct_cmd
      ->add_option("--budget-ms", reconstruct.budget_ms,
                   "poisson: stop with an error past this time")
      ->capture_default_str();
  reconstruct_cmd->add_option("--out", reconstruct.out_path, "Mesh: .ply, .obj or .stl")
      ->required();
  reconstruct_cmd
      ->add_option("--camera", reconstruct.camera_path,
                   "Camera YAML: puts an unorganised cloud (a selection) on its pixel grid")
      ->check(CLI::ExistingFile);
  reconstruct_cmd->add_flag("--json", reconstruct.json,
                            "Print one JSON line: points, vertices, faces, reconstruct_ms");

  DemoOptions demo;
  CLI::App* demo_cmd = app.add_subcommand(
      "demo",
      "The main job: the virtual partial nephrectomy, one unconstrained and one constrained "
      "trial by a simulated surgeon, with the metrics table and the AR overlays");
  demo_cmd->add_option("--out", demo.out_dir, "Output folder")->capture_default_str();
  demo_cmd->add_option("--seed", demo.seed, "Participant and noise seed")->capture_default_str();
  demo_cmd->add_option("--time-limit", demo.time_limit_s, "Seconds of simulated time per trial")
      ->capture_default_str();

  auto add_scene_options = [](CLI::App* cmd, SceneOptions* scene) {
    cmd->add_option("--kidney", scene->kidney,
                    "Kidney mesh (OBJ, STL, PLY, VTK) instead of the "
                    "built-in scene")
        ->check(CLI::ExistingFile);
    cmd->add_option("--tumour", scene->tumour, "Tumour mesh (default: a sphere on the kidney)")
        ->check(CLI::ExistingFile);
    cmd->add_option("--arteries", scene->arteries,
                    "Artery mesh (default: two laid around the tumour)")
        ->check(CLI::ExistingFile);
    cmd->add_option("--scale", scene->scale, "Metres per mesh unit (0: guess metres or mm)")
        ->capture_default_str();
    cmd->add_option("--focal-px", scene->focal_px, "Endoscope focal length")->capture_default_str();
    cmd->add_option("--baseline-mm", scene->baseline_mm, "Endoscope baseline")
        ->capture_default_str();
    cmd->add_option("--depth", scene->depth,
                    "The safety area's cloud: exact, or stereo (SGBM on the rendered pair)")
        ->capture_default_str();
  };
  demo_cmd
      ->add_option_function<std::string>(
          "--reactions", [&demo](const std::string& v) { demo.reactions = v == "on"; },
          "on: the simulated surgeon reacts to cues; off: never, so only the force keeps the "
          "tool out")
      ->check(CLI::IsMember({"on", "off"}))
      ->default_str("on");
  add_scene_options(demo_cmd, &demo.scene);

  StudyOptions study;
  CLI::App* study_cmd = app.add_subcommand(
      "study",
      "The thesis's user study in simulation: participants x repetitions x both modalities, "
      "then `analyze` on the trials");
  study_cmd->add_option("--participants", study.participants)->capture_default_str();
  study_cmd->add_option("--repetitions", study.repetitions)->capture_default_str();
  study_cmd->add_option("--out", study.out_dir, "Output folder")->capture_default_str();
  study_cmd->add_option("--seed", study.seed, "Participants' skills and noise")
      ->capture_default_str();
  study_cmd->add_option("--time-limit", study.time_limit_s, "Seconds of simulated time per trial")
      ->capture_default_str();
  study_cmd->add_option("--threads", study.threads, "Trials in parallel (0: one per core)")
      ->capture_default_str();
  study_cmd
      ->add_option_function<std::string>(
          "--reactions",
          [&study](const std::string& v) { study.reactions = v == "on"; },
          "on: the simulated surgeon reacts to cues (collisions, the bar, the force); off: never, "
          "so the force on the master is the only difference between the modalities")
      ->check(CLI::IsMember({"on", "off"}))
      ->default_str("on");
  study_cmd->add_flag("!--no-ablation", study.ablation,
                      "Skip the ablation ({force, cues} x {on, off}: 3 more protocols)");
  add_scene_options(study_cmd, &study.scene);

  AnalyzeOptions analyze;
  CLI::App* analyze_cmd = app.add_subcommand(
      "analyze",
      "Thesis Tables 4.1-4.2 from a trials CSV (simulated or recorded): medians, rank-sum and "
      "Lilliefors tests, report.md, summary.json, box plots");
  analyze_cmd->add_option("--trials", analyze.trials_path, "trials.csv")
      ->required()
      ->check(CLI::ExistingFile);
  analyze_cmd->add_option("--out", analyze.out_dir, "Output folder")->required();
  analyze_cmd->add_option("--title", analyze.title, "The report's title")->capture_default_str();

  ReplayCommandOptions replay;
  CLI::App* replay_cmd = app.add_subcommand(
      "replay",
      "A recorded dVRK session (rosbag) through keepout_node's own logic, offline: the wrench "
      "at every haptic tick, as CSV");
  replay_cmd->add_option("--bag", replay.bag_path, "The recorded .bag")
      ->required()
      ->check(CLI::ExistingFile);
  replay_cmd
      ->add_option("--config", replay.config_path,
                   "The node's YAML config for that session (default: built-in defaults)")
      ->check(CLI::ExistingFile);
  replay_cmd->add_option("--out", replay.out_csv, "Output CSV, one row per tick")->required();

  PipelineOptions pipeline;
  CLI::App* pipeline_cmd = app.add_subcommand(
      "pipeline",
      "The pipeline with timings on a synthetic tissue surface: draw with a simulated master, "
      "select (against PNPOLY), build point-set, grid and Poisson volumes, probe them");
  pipeline_cmd->add_option("--out", pipeline.out_dir, "Output folder")->capture_default_str();
  pipeline_cmd->add_option("--seed", pipeline.seed, "Scene and hand seed")->capture_default_str();

  CLI::App* bench_cmd =
      app.add_subcommand("bench", "Benchmarks: keepout against the thesis's baselines");
  bench_cmd->require_subcommand(1);
  CLI::App* bench_selection = bench_cmd->add_subcommand(
      "selection",
      "PNPOLY vs keepout selection (thesis Table 3.1 sizes, 640x480 to 1.31 M points)");
  bench_selection->allow_extras();
  bench_selection->prefix_command();
  CLI::App* bench_closest = bench_cmd->add_subcommand(
      "closest",
      "keepout k-d tree and BVH vs VTK's locators (10 k to 1 M points, 100 k triangles)");
  bench_closest->allow_extras();
  bench_closest->prefix_command();
  CLI::App* bench_haptics = bench_cmd->add_subcommand(
      "haptics",
      "The real 1 kHz loop on a 640x480 volume with a moving tool, and draw-to-feel vs the thesis "
      "path ([--seconds N] [--load P] [--pose-rate HZ] [--repeats R])");
  bench_haptics->allow_extras();
  bench_haptics->prefix_command();
  CLI::App* bench_stereo = bench_cmd->add_subcommand(
      "stereo", "The depth pipeline vs plain OpenCV SGBM, 640x480 and 720x576 ([--frames N])");
  bench_stereo->allow_extras();
  bench_stereo->prefix_command();

  CLI::App* bench_surface = bench_cmd->add_subcommand(
      "surface",
      "keepout's Poisson vs PCL's (Table 3.2 sizes to 100 k points, bunny, kidney) and the grid "
      "mesh vs PCL's OrganizedFastMesh ([--repeats N] [--quick])");
  bench_surface->allow_extras();
  bench_surface->prefix_command();
  CLI::App* bench_ros = bench_cmd->add_subcommand(
      "ros",
      "keepout_node's pose-in to wrench-out latency at 1 kHz vs a bare roscpp echo, on a private "
      "rosmaster ([--seconds S])");
  bench_ros->allow_extras();
  bench_ros->prefix_command();

  try {
    app.parse(argc, argv);
  } catch (const CLI::ParseError& e) {
    if (e.get_exit_code() == 0) return app.exit(e);  // --help
    std::fprintf(stderr, "keepout: %s (see keepout --help)\n", e.what());
    return 2;
  }

  keepout::SetReadLimits(limits);
  try {
    if (*select_cmd) {
      active = "keepout select";
      return RunSelect(select);
    }
    if (*closest_cmd) {
      active = "keepout closest";
      return RunClosest(closest);
    }
    if (*force_cmd) {
      active = "keepout force";
      if (camera_origin.size() == 3)
        force.camera_origin = {camera_origin[0], camera_origin[1], camera_origin[2]};
      return RunForce(force);
    }
    if (*stereo_cmd) {
      active = "keepout stereo";
      return RunStereo(stereo);
    }
    if (*convert_cmd) {
      active = "keepout convert-calib";
      return RunConvertCalib(convert);
    }
    if (*calibrate_cmd) {
      active = "keepout calibrate";
      return RunCalibrate(calibrate);
    }
    if (*board_cmd) {
      active = "keepout board";
      return RunBoard(board);
    }
    if (*reconstruct_cmd) {
      active = "keepout reconstruct";
      return RunReconstruct(reconstruct);
    }
    if (*demo_cmd) {
      active = "keepout demo";
      return RunDemo(demo);
    }
    if (*study_cmd) {
      active = "keepout study";
      return RunStudy(study);
    }
    if (*analyze_cmd) {
      active = "keepout analyze";
      return RunAnalyze(analyze);
    }
    if (*replay_cmd) {
      active = "keepout replay";
      return RunReplay(replay);
    }
    if (*pipeline_cmd) {
      active = "keepout pipeline";
      return RunPipeline(pipeline);
    }
    if (*bench_selection) {
      active = "keepout bench selection";
      return RunBench("selection", bench_selection->remaining());
    }
    if (*bench_closest) {
      active = "keepout bench closest";
      return RunBench("closest", bench_closest->remaining());
    }
    if (*bench_surface) {
      active = "keepout bench surface";
      return RunBench("surface", bench_surface->remaining());
    }
    if (*bench_stereo) {
      active = "keepout bench stereo";
      return RunBench("stereo", bench_stereo->remaining());
    }
    if (*bench_ros) {
      active = "keepout bench ros";
      return RunBench("ros", bench_ros->remaining());
    }
    if (*bench_haptics) {
      active = "keepout bench haptics";
      return RunBench("haptics", bench_haptics->remaining());
    }
  } catch (const keepout::InputError& e) {
    // One line on stderr, whatever a library put in the message.
    std::string message = e.what();
    std::replace(message.begin(), message.end(), '\n', ' ');
    std::fprintf(stderr, "%s: error: %s\n", active.c_str(), message.c_str());
    return 2;
  } catch (const std::exception& e) {
    std::fprintf(stderr, "%s: internal error: %s\n", active.c_str(), e.what());
    return 1;
  }
  return 2;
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
