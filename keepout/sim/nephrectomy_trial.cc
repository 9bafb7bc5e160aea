#include "keepout/sim/nephrectomy_trial.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <random>
#include <string>
#include <utility>

#include <opencv2/imgproc.hpp>

#include "keepout/common/contract.h"
#include "keepout/common/error.h"
#include "keepout/console/console_session.h"
#include "keepout/console/live_console.h"
#include "keepout/constraint/keep_out_solid.h"
#include "keepout/pointer/lasso_pointer.h"
#include "keepout/sim/scripted_master.h"
#include "keepout/sim/trial_metrics.h"

namespace keepout {
namespace {

constexpr double kPi = 3.14159265358979323846;
constexpr double kInf = std::numeric_limits<double>::infinity();

// An Ornstein-Uhlenbeck process: mean 0, standard deviation sigma, correlation time tau.
class Drift {
 public:
  Drift(double sigma, double tau) : sigma_(sigma), tau_(tau) {}
  double Step(double dt, std::mt19937_64* rng) {
    const double decay = std::exp(-dt / tau_);
    value_ = decay * value_ + sigma_ * std::sqrt(1 - decay * decay) * normal_(*rng);
    return value_;
  }
  double value() const { return value_; }
  void set(double v) { value_ = v; }

 private:
  double sigma_, tau_, value_ = 0;
  std::normal_distribution<double> normal_;
};

// Physiological tremor on one axis: three sines between 8 and 12 Hz, RMS `amplitude`.
class Tremor {
 public:
  Tremor(double amplitude, std::mt19937_64* rng) {
    std::uniform_real_distribution<double> hz(8.0, 12.0), phase(0, 2 * kPi);
    for (int k = 0; k < 3; ++k) {
      omega_[k] = 2 * kPi * hz(*rng);
      phase_[k] = phase(*rng);
    }
    amplitude_ = amplitude * std::sqrt(2.0 / 3.0);
  }
  double At(double t) const {
    double sum = 0;
    for (int k = 0; k < 3; ++k) sum += std::sin(omega_[k] * t + phase_[k]);
    return amplitude_ * sum;
  }

 private:
  double omega_[3], phase_[3], amplitude_;
};

// Bin k of a 360-bin circular profile at angle theta (radians), linearly interpolated.
double Profile(const std::array<double, SiteMap::kBins>& bins, double theta) {
  double deg = theta * 180.0 / kPi;
  deg = deg - 360.0 * std::floor(deg / 360.0);
  const auto k0 = static_cast<std::size_t>(deg) % SiteMap::kBins;
  const std::size_t k1 = (k0 + 1) % SiteMap::kBins;
  const double w = deg - std::floor(deg);
  return (1 - w) * bins[k0] + w * bins[k1];
}

// The surgeon's planned margin in each direction: `margin`, moved `awareness` of the way to the
// middle of a passage narrower than twice that, anticipated (a minimum over ±10°) and smoothed
// (±5°).
std::array<double, SiteMap::kBins> PlannedMargin(const SiteMap& map, double margin,
                                                 double awareness) {
  std::array<double, SiteMap::kBins> wanted{}, low{}, smooth{};
  for (int k = 0; k < SiteMap::kBins; ++k) {
    const double middle = 0.5 * map.passage[static_cast<std::size_t>(k)];
    wanted[static_cast<std::size_t>(k)] = margin - awareness * std::max(0.0, margin - middle);
  }
  auto at = [](const std::array<double, SiteMap::kBins>& a, int k) {
    return a[static_cast<std::size_t>(((k % SiteMap::kBins) + SiteMap::kBins) % SiteMap::kBins)];
  };
  for (int k = 0; k < SiteMap::kBins; ++k) {
    double m = kInf;
    for (int j = -10; j <= 10; ++j) m = std::min(m, at(wanted, k + j));
    low[static_cast<std::size_t>(k)] = m;
  }
  for (int k = 0; k < SiteMap::kBins; ++k) {
    double sum = 0;
    for (int j = -5; j <= 5; ++j) sum += at(low, k + j);
    smooth[static_cast<std::size_t>(k)] = sum / 11;
  }
  return smooth;
}

// The outline of the arteries the surgeon means to draw (left image pixels): the artery pixels
// grown by `margin_px`, their outer contour (the largest, if they fall apart), pushed in and out
// by a smooth error of up to `error_px`.
std::vector<Eigen::Vector2d> IntendedOutline(const cv::Mat& object, double margin_px,
                                             double error_px, std::mt19937_64* rng) {
  const std::vector<Eigen::Vector2d> simple = ArteryOutline(object, margin_px, 1.0);
  const std::size_t n = simple.size();
  // A smooth error along the outline's normal: a few harmonics of its length.
  std::uniform_real_distribution<double> phase(0, 2 * kPi);
  const double p1 = phase(*rng), p2 = phase(*rng), p3 = phase(*rng);
  std::vector<Eigen::Vector2d> outline;
  outline.reserve(n);
  for (std::size_t i = 0; i < n; ++i) {
    const Eigen::Vector2d& prev = simple[(i + n - 1) % n];
    const Eigen::Vector2d& here = simple[i];
    const Eigen::Vector2d& next = simple[(i + 1) % n];
    Eigen::Vector2d tangent = next - prev;
    if (tangent.norm() < 1e-9) tangent = {1, 0};
    const Eigen::Vector2d normal(tangent.y(), -tangent.x());
    const double s = 2 * kPi * static_cast<double>(i) / static_cast<double>(n);
    const double e = error_px * (0.6 * std::sin(3 * s + p1) + 0.3 * std::sin(7 * s + p2) +
                                 0.1 * std::sin(13 * s + p3));
    outline.push_back(here + e * normal.normalized());
  }
  return outline;
}

std::uint64_t TrialSeed(const Participant& p, int repetition, Modality modality) {
  std::seed_seq seq{p.seed, static_cast<std::uint32_t>(p.id),
                    static_cast<std::uint32_t>(repetition), static_cast<std::uint32_t>(modality)};
  std::uint32_t out[2];
  seq.generate(out, out + 2);
  return (static_cast<std::uint64_t>(out[0]) << 32) | out[1];
}

// The constrained trial's console while the area follows the tissue: the live console, fed the
// endoscope's frames. A new area is built at once (the surgeon waits for it, as the node's
// builder is free then); refreshes are taken as a builder busy for `rebuild_every` frames would
// take them: the latest each time it is free, the older ones dropped (the node's build slot).
class FollowingConsole final : public ConsoleOutputs {
 public:
  FollowingConsole(const LiveConsoleConfig& config, int rebuild_every)
      : rebuild_every_(rebuild_every), console_(config, this) {}
  LiveConsole& console() { return console_; }
  const std::shared_ptr<const SafetyVolume>& volume() const { return volume_; }
  // The state and reason lines since the last call, as /keepout/state would have said them.
  std::vector<std::string> TakeLines() { return std::exchange(lines_, {}); }

  void SetTool(const ToolSample& /*tool*/) noexcept override {}
  void SetVolume(std::shared_ptr<const SafetyVolume> volume) override {
    volume_ = std::move(volume);
  }
  void StateChanged(ConsoleState state, const std::string& reason,
                    const std::shared_ptr<const SafetyArea>& /*area*/) override {
    lines_.push_back(std::string(ConsoleStateName(state)) + ": " + reason);
  }
  void Build(AreaJob job) override {
    (job.refresh.empty() ? areas_ : refreshes_).push_back(std::move(job));
  }
  void Warn(const std::string& /*what*/) override {}

  // The lassos that closed: built now, in order.
  void BuildNewAreas() {
    while (!areas_.empty()) {
      const AreaJob job = std::move(areas_.front());
      areas_.erase(areas_.begin());
      console_.RunJob(job);
    }
  }
  // After each frame: the builder, when it is free, rebuilds from the latest refresh.
  void AfterFrame() {
    BuildNewAreas();
    ++frames_;
    if (refreshes_.empty()) return;
    if (rebuild_every_ > 0 && frames_ % rebuild_every_ == 0) {
      const AreaJob job = std::move(refreshes_.back());
      refreshes_.clear();
      console_.RunJob(job);
    } else if (rebuild_every_ == 0) {
      refreshes_.clear();
    }
  }

 private:
  int rebuild_every_;
  int frames_ = 0;
  std::vector<AreaJob> areas_, refreshes_;
  std::shared_ptr<const SafetyVolume> volume_;
  std::vector<std::string> lines_;
  LiveConsole console_;  // last: it may report to the members above while it is constructed
};

}  // namespace

void TrialConfig::Validate() const {
  RequireAbove("trial.time_limit_s", time_limit_s, 0);
  RequireAbove("trial.tick_s", tick_s, 0);
  RequireAbove("trial.tool_radius_m", tool_radius_m, 0);
  RequireAbove("trial.jaw_length_m", jaw_length_m, 0);
  RequireAbove("trial.contact_tolerance_m", contact_tolerance_m, 0);
  RequireAbove("trial.trajectory_period_s", trajectory_period_s, 0);
  RequireAtLeast("trial.collision_debounce_s", collision_debounce_s, 0);
  haptics.Validate("trial.haptics");
  surgeon.Validate();
  motion.Validate();
  RequireAtLeast("trial.rebuild_every_frames", rebuild_every_frames, 0);
  RequireWithin("trial.pixel_step", pixel_step, 1, KeepOutSolidParams::kMaxPixelStep);
}

NephrectomyTask::NephrectomyTask(NephrectomyScene scene, const StereoRig& rig, DepthSource depth)
    : scene_(std::move(scene)), rig_(rig) {
  scene_.Validate();
  rig_.Validate();
  map_ = MapSite(scene_);
  auto [left, right] = RenderEndoscopePair(scene_, rig_);
  left_ = std::move(left);
  right_ = std::move(right);
  if (depth == DepthSource::kStereo) stereo_cloud_ = StereoCloud(rig_, left_, right_);
  kidney_ = std::make_unique<MeshVolume>(scene_.kidney, Eigen::Vector3d::Zero(),
                                         MeshVolume::Orientation::kWinding);
  kidney_height_ = std::make_unique<HeightMap>(scene_, scene_.kidney);
  tumour_ = std::make_unique<MeshVolume>(scene_.tumour, Eigen::Vector3d::Zero(),
                                         MeshVolume::Orientation::kWinding);
  for (const TriangleMesh& artery : scene_.arteries) {
    arteries_.push_back(std::make_unique<MeshVolume>(artery, Eigen::Vector3d::Zero(),
                                                     MeshVolume::Orientation::kWinding));
  }
}

double NephrectomyTask::KidneyDistance(const Eigen::Vector3d& p_C) const {
  return kidney_->Query(p_C).d_m;
}

double NephrectomyTask::TumourDistance(const Eigen::Vector3d& p_C) const {
  return tumour_->Query(p_C).d_m;
}

Eigen::Vector3d NephrectomyTask::JawAxis(const Eigen::Vector3d& tip_C) {
  return tip_C.norm() > 0 ? Eigen::Vector3d(-tip_C.normalized()) : Eigen::Vector3d(0, 0, -1);
}

double NephrectomyTask::ArteryClearance(const Eigen::Vector3d& tip_C,
                                        const TrialConfig& config) const {
  // The jaws: a segment from the tip back along the line of sight (the axis the haptic loop is
  // given too), sampled every 0.3 mm.
  const Eigen::Vector3d back = JawAxis(tip_C);
  const int samples = 1 + static_cast<int>(std::ceil(config.jaw_length_m / 0.0003));
  double nearest = kInf;
  for (const auto& artery : arteries_) {
    const double at_tip = artery->Query(tip_C).d_m;
    nearest = std::min(nearest, at_tip);
    if (at_tip > config.jaw_length_m + 0.001) continue;  // the whole jaw is clear of this one
    for (int k = 1; k < samples; ++k) {
      const double s = config.jaw_length_m * k / (samples - 1);
      nearest = std::min(nearest, artery->Query(tip_C + s * back).d_m);
    }
  }
  return nearest - config.tool_radius_m;
}

double NephrectomyTask::ArteryClearanceAt(const Eigen::Vector3d& tip_C,
                                          const MovingAnatomy& anatomy, double t,
                                          const TrialConfig& config) const {
  if (!anatomy.moving()) return ArteryClearance(tip_C, config);
  // The jaws in C (the line of sight does not move with the tissue), each sample taken to the
  // tissue's rest frame, where the arteries' meshes are.
  const Eigen::Vector3d back = JawAxis(tip_C);
  const int samples = 1 + static_cast<int>(std::ceil(config.jaw_length_m / 0.0003));
  // A jaw sample lies within jaw_length / (1 − L) of the tip in the rest frame.
  const double reach = config.jaw_length_m / (1 - anatomy.Lipschitz()) + 0.001;
  std::vector<Eigen::Vector3d> rest;  // the jaw samples in the rest frame, mapped when needed
  double nearest = kInf;
  const Eigen::Vector3d tip_rest = anatomy.ToRest(tip_C, t);
  for (const auto& artery : arteries_) {
    const double at_tip = artery->Query(tip_rest).d_m;
    nearest = std::min(nearest, at_tip);
    if (at_tip > reach) continue;
    if (rest.empty()) {
      for (int k = 1; k < samples; ++k) {
        const double s = config.jaw_length_m * k / (samples - 1);
        rest.push_back(anatomy.ToRest(tip_C + s * back, t));
      }
    }
    for (const Eigen::Vector3d& q : rest) nearest = std::min(nearest, artery->Query(q).d_m);
  }
  return nearest - config.tool_radius_m;
}

TrialResult NephrectomyTask::Run(Modality modality, const Participant& participant, int repetition,
                                 const TrialConfig& config, TrialRecording* recording) const {
  config.Validate();
  const SurgeonModel& body = config.surgeon;
  const double skill = std::clamp(participant.skill, 0.0, 1.0);
  std::mt19937_64 rng(TrialSeed(participant, repetition, modality));
  TrialResult result;
  result.modality = modality;
  result.participant = participant.id;
  result.repetition = repetition;
  TrialRecording local;
  TrialRecording& rec = recording ? *recording : local;
  rec = {};
  // The tissue's clock runs from the first frame on, through the drawing and the cut.
  const MovingAnatomy anatomy(config.motion, scene_);
  double tissue_start = 0;  // the tissue's time when the cut begins

  // 1. Constrained: the surgeon draws the safety area around the arteries with the master,
  //    through the console the ROS node runs (thesis Fig. 3.18): the pointer pedal, the gripper
  //    closed to draw and opened to close the lasso, the area built from the latest frame and
  //    armed.
  std::shared_ptr<const SafetyVolume> volume, bar_volume;
  std::vector<Eigen::Vector3d> guarded;  // artery points of the area, in the rest frame
  const bool following = modality == Modality::kConstrained && config.follow && anatomy.moving();
  std::unique_ptr<FollowingConsole> live;  // with `following`: the console, after the drawing
  const PointCloud* cloud = &area_cloud();
  const bool stereo = stereo_cloud_.has_value();
  const double frame_period = 1.0 / config.motion.camera_hz;
  double next_frame = 0;  // the next frame's time on the tissue's (and the console's) clock
  // A frame of the moving scene to the live console: the left image and its cloud (the exact
  // depth, or the stereo pipeline's on the pair).
  auto feed_live = [&](double t) {
    if (stereo) {
      auto [left, right] = RenderEndoscopePairAt(scene_, anatomy, t, rig_);
      live->console().OnImage(t, left.colour, t, /*left=*/true);
      live->console().OnCloud(t, StereoCloud(rig_, left, right));
    } else {
      EndoscopeImage left = RenderEndoscopeAt(scene_, anatomy, t, rig_.left);
      live->console().OnImage(t, left.colour, t, /*left=*/true);
      live->console().OnCloud(t, std::move(left.cloud));
    }
  };
  if (modality == Modality::kConstrained) {
    ConsoleConfig console;
    console.pointer.workspace = MasterWorkspace::RightMtm();
    console.build_threads = 1;  // the study runs its trials in parallel
    console.solid.thickness_m = config.haptics.law.thickness_m;
    console.solid.pixel_step = config.pixel_step;
    ConsoleSession session(console);
    if (following) {
      LiveConsoleConfig live_config;
      live_config.console = console;
      live_config.follow_tissue = true;
      live_config.follow_rigid = true;  // the clouds come in (the stereo ones computed here)
      live_config.fade_out_s = config.haptics.ramp_s;
      live = std::make_unique<FollowingConsole>(live_config, config.rebuild_every_frames);
      live->console().OnCamera(rig_.left);
      live->TakeLines();  // the console's first line (idle) is not the drawing's
    }
    std::uint64_t logged = 0;
    auto log_console = [&] {
      if (live) {
        for (std::string& line : live->TakeLines()) rec.console.push_back(std::move(line));
        return;
      }
      if (session.revision() == logged) return;
      logged = session.revision();
      rec.console.push_back(std::string(ConsoleStateName(session.state())) + ": " +
                            session.reason());
    };
    // The virtual endoscope streams at the camera's rate (30 Hz). Each frame's cloud is computed
    // only when a lasso closes on it, as the node's stereo input computes one. While the scene
    // holds still every frame is the same cloud; while it moves, the frame shows the scene where
    // it is at the frame's time.
    auto frame_at = [&](double t) {
      auto frame = std::make_shared<CloudFrame>();
      frame->camera = rig_.left;
      frame->time_s = t;
      if (!anatomy.moving()) {
        frame->deferred = [cloud] { return *cloud; };
      } else {
        frame->deferred = [this, &anatomy, t, stereo] {
          auto [left, right] = RenderEndoscopePairAt(scene_, anatomy, t, rig_);
          return stereo ? StereoCloud(rig_, left, right) : std::move(left.cloud);
        };
      }
      return frame;
    };
    double clock = 0;  // the console's clock, over every attempt
    std::shared_ptr<const SafetyArea> area;
    double area_time = 0;  // the frame the area was selected from
    for (int attempt = 0; attempt < 3 && !area; ++attempt) {
      const std::vector<Eigen::Vector2d> outline = IntendedOutline(
          left_.object,
          BySkill(body.outline_margin_novice_px, body.outline_margin_expert_px, skill),
          BySkill(body.outline_error_novice_px, body.outline_error_expert_px, skill), &rng);
      MasterScript script;
      script.seed = static_cast<std::uint32_t>(rng());
      script.tremor_amplitude_m = BySkill(0.00015, 0.00005, skill);
      ScriptSummary summary;
      PointerConfig trace = console.pointer;
      trace.image_width = rig_.left.width;
      trace.image_height = rig_.left.height;
      const std::vector<MasterSample> samples =
          TraceOutlineWithMaster(outline, trace, script, &summary);
      // The frames due by time t. The live console is given the latest one whenever a lasso can
      // close on it (the gripper not fully closed): the frames in between would only be
      // replaced unseen, as no area is followed while it is drawn.
      auto frames_until = [&](double t, bool lasso_may_close) {
        if (!live) {
          for (; next_frame <= t; next_frame += frame_period) session.OnCloud(frame_at(next_frame));
          return;
        }
        if (next_frame > t || !lasso_may_close) return;
        const double latest =
            next_frame + frame_period * std::floor((t - next_frame) / frame_period);
        feed_live(latest);
        next_frame = latest + frame_period;
      };
      frames_until(clock, true);
      if (live) {
        live->console().OnPedal(clock, Pedal::kPointer, PedalEvent::kTapped);
      } else {
        session.OnPedal(Pedal::kPointer, PedalEvent::kTapped, clock);
      }
      log_console();
      bool clutched = false;
      for (const MasterSample& sample : samples) {
        const double t = clock + sample.time_s;
        frames_until(t, sample.gripper_rad >= console.pointer.close_below_rad);
        if (live) {
          LiveConsole& c = live->console();
          if (sample.clutch != clutched) {
            c.OnPedal(t, Pedal::kClutch,
                      sample.clutch ? PedalEvent::kPressed : PedalEvent::kReleased);
            clutched = sample.clutch;
          }
          c.OnGripper(t, sample.gripper_rad);
          c.OnMasterPose(t, sample.p_M);
          live->BuildNewAreas();
          log_console();
          const LiveConsole::Snapshot now = c.Read();
          if (!now.areas.empty()) {
            area = now.areas.back().area;
            rec.lasso = Lasso::FromVertices(area->lasso_px);
            area_time = now.cloud ? now.cloud->time_s : t;
            break;
          }
          continue;
        }
        session.OnClutch(sample.clutch);
        session.OnGripper(sample.gripper_rad);
        std::optional<AreaJob> job = session.OnMaster(t, sample.p_M);
        log_console();
        if (job) {
          rec.lasso = job->lasso;
          area_time = job->frame->time_s;
          AreaOutcome outcome = BuildSafetyArea(*job, console.build_threads, console.solid);
          const std::string refusal = outcome.refusal;
          session.OnAreaOutcome(job->id, std::move(outcome));
          // The drawn area holds nothing to protect: the trial cannot be run.
          if (!session.area()) throw InputError(refusal);
          log_console();
          area = session.area();
        }
      }
      result.drawing_time_s += summary.duration_s;
      clock += samples.empty() ? 1.0 : samples.back().time_s + 1.0;
    }
    if (!area) {
      throw InputError("the simulated surgeon could not draw the area: " +
                       (live ? live->console().Read().reason : session.reason()));
    }
    rec.selected = area->selected;
    result.volume_points = rec.selected.size();
    if (config.force) volume = live ? live->volume() : session.volume();
    // Without the force the bar still shows the distance to the solid.
    bar_volume = area->volume;
    tissue_start = clock;
    for (const Eigen::Vector3d& p : area->points_C) {
      const Eigen::Vector3d q = anatomy.ToRest(p, area_time);
      for (const auto& artery : arteries_) {
        if (std::abs(artery->Query(q).d_m) < 1e-4) {
          guarded.push_back(q);
          break;
        }
      }
    }
    if (guarded.size() > 64) {  // evenly along the area's points
      std::vector<Eigen::Vector3d> some;
      for (std::size_t k = 0; k < 64; ++k) some.push_back(guarded[k * guarded.size() / 64]);
      guarded = std::move(some);
    }
  }
  std::vector<double> volume_errors;
  double next_error = 0;

  // 2. The cut. The intended path runs round the tumour's footprint at the planned margin,
  //    counter-clockwise from near the top.
  const double margin = BySkill(body.margin_novice_m, body.margin_expert_m, skill);
  const std::array<double, SiteMap::kBins> planned =
      PlannedMargin(map_, margin, body.passage_awareness);
  const double speed = BySkill(body.speed_novice_m_per_s, body.speed_expert_m_per_s, skill);
  const double reaction = BySkill(body.reaction_novice_s, body.reaction_expert_s, skill);
  const double pause = BySkill(body.pause_novice_s, body.pause_expert_s, skill);
  Drift across(BySkill(body.drift_novice_m, body.drift_expert_m, skill), body.drift_time_s);
  Drift depth(body.depth_drift_m, body.drift_time_s);
  Drift pace(body.speed_variation, 2.0);
  const double tremor_rms = BySkill(body.tremor_novice_m, body.tremor_expert_m, skill);
  const Tremor tremor_x(tremor_rms, &rng), tremor_y(tremor_rms, &rng), tremor_z(tremor_rms, &rng);
  double theta = kPi / 2 + std::uniform_real_distribution<double>(-0.5, 0.5)(rng);

  const Eigen::Vector2d o = map_.tumour_centre;
  const double tumour_edge_floor = 0.2 * margin;  // never aims closer to the tumour than this
  double last_surface = 0;  // the kidney's height under the aim (kept where none is found)
  auto intended = [&](double angle, double offset) {
    const double r = Profile(map_.tumour_radius, angle) +
                     std::max(Profile(planned, angle) + offset, tumour_edge_floor);
    const Eigen::Vector2d uv = o + r * Eigen::Vector2d(std::cos(angle), std::sin(angle));
    if (const std::optional<double> h = kidney_height_->At(uv)) last_surface = *h;
    return scene_.FromPlane(uv, last_surface - body.press_depth_m);
  };

  // A point of the tissue carried to where the surgeon sees it (a moment ago), as much as the
  // surgeon compensates the motion.
  auto followed = [&](const Eigen::Vector3d& q, double tissue_t) {
    const Eigen::Vector3d seen = anatomy.ToCamera(q, tissue_t - body.tissue_follow_lag_s);
    return Eigen::Vector3d(q + body.tissue_following * (seen - q));
  };
  HandOnMaster hand(body, followed(intended(theta, 0), tissue_start));
  Eigen::Vector3d aim_prev = hand.tool_C();

  HapticConfig haptics = config.haptics;
  haptics.tool.jaw_length_m = config.jaw_length_m;
  haptics.tool.radius_m = config.tool_radius_m;
  HapticController controller(haptics);
  HapticController bar(haptics);  // the proximity bar's distance when the force is off
  CutTracker cut(o, map_.tumour_area_m2, &map_.tumour_radius);
  CollisionCounter collisions(config.collision_debounce_s);
  const double dt = config.tick_s;
  double next_sample = 0, paused_until = -1, react_at = -1, ready_at = 0;
  bool react_pauses = false;
  double avoid = 0;
  const double avoid_decay = std::exp(-config.tick_s / body.avoid_memory_s);
  double best_clearance = kInf;
  bool was_cutting = false;
  double t = 0;
  for (; t < config.time_limit_s; t += dt) {
    // The hand: where the surgeon means the tool to be, plus drift and tremor.
    const double offset = across.Step(dt, &rng);
    const double lift = depth.Step(dt, &rng);
    const double pace_now = pace.Step(dt, &rng);
    const double tissue_t = tissue_start + t;
    // The endoscope's frames reach the live console at the camera's rate; the loop holds what it
    // hands over.
    for (; live && next_frame <= tissue_t; next_frame += frame_period) {
      feed_live(next_frame);
      live->AfterFrame();
      if (!live->console().Read().warning.empty()) ++result.lost_frames;
      bar_volume = live->volume();
      if (config.force) volume = bar_volume;
      for (std::string& line : live->TakeLines()) rec.console.push_back(std::move(line));
    }
    // Where on the tissue the surgeon means the tool to be, where the surgeon sees that tissue.
    const Eigen::Vector3d aim =
        followed(intended(theta, offset + avoid) + lift * scene_.normal_C, tissue_t) +
        Eigen::Vector3d(tremor_x.At(t), tremor_y.At(t), tremor_z.At(t));
    const Eigen::Vector3d aim_velocity =
        t > 0 ? Eigen::Vector3d((aim - aim_prev) / dt) : Eigen::Vector3d::Zero();
    aim_prev = aim;
    const Eigen::Vector3d tool = hand.tool_C();
    const Eigen::Vector3d port = body.motion_scale * hand.master();  // in the tool's units

    // The haptic loop's tick, on the library's own code.
    const ToolSample pose{.stamp_s = 1.0 + t, .p_CT = tool, .has_master = true, .p_CM = port,
                          .has_axis = true, .axis_C = JawAxis(tool)};
    const HapticOutput out = controller.Step(1.0 + t, pose, volume.get());
    const Eigen::Vector3d force = out.f_C;
    const double bar_d = volume || !bar_volume ? out.d_m : bar.Step(1.0 + t, pose, bar_volume.get()).d_m;
    result.peak_force_N = std::max(result.peak_force_N, force.norm());

    // What happens in the scene: on the tissue where it is now.
    const Eigen::Vector3d tool_rest = anatomy.ToRest(tool, tissue_t);
    const double clearance = ArteryClearanceAt(tool, anatomy, tissue_t, config);
    const bool colliding = clearance < 0;
    const bool cutting = KidneyDistance(tool_rest) <= config.contact_tolerance_m;
    collisions.Update(t, colliding);
    result.max_penetration_m = std::max(result.max_penetration_m, -clearance);
    if (cutting && !was_cutting && !rec.cut_C.empty()) rec.cut_breaks.push_back(rec.cut_C.size());
    if (cutting) rec.cut_C.push_back(tool_rest);
    was_cutting = cutting;
    cut.Update(scene_.ToPlane(tool_rest), cutting);
    if (cutting && TumourDistance(tool_rest) < 0) result.cut_tumour = true;
    const double volume_d = bar_d;  // +inf without a volume
    const TrialSample sample{t, tool, force, tool_rest, clearance, volume_d, cutting, colliding};
    if (clearance < best_clearance) {
      best_clearance = clearance;
      rec.snapshot_cut_points = rec.cut_C.size();
      rec.snapshot = sample;
    }
    if (!guarded.empty() && bar_volume && t >= next_error) {
      for (const Eigen::Vector3d& q : guarded) {
        volume_errors.push_back(std::abs(bar_volume->Query(anatomy.ToCamera(q, tissue_t)).d_m));
      }
      next_error += 0.1;
    }
    if (t >= next_sample) {
      rec.samples.push_back(sample);
      next_sample += config.trajectory_period_s;
    }
    if (cut.encloses()) {
      result.completed = true;
      break;
    }

    // The surgeon reacts to cues (SurgeonModel): a visible collision, and with the aids the red
    // bar and the felt force. Each reaction steps away from the artery; a collision also stops.
    avoid *= avoid_decay;
    if (config.reactions && react_at < 0 && t >= ready_at) {
      const bool warned = volume_d < body.warn_distance_m;  // the bar exists with a volume only
      const bool felt = force.norm() > body.force_cue_N;
      if (felt) {
        react_at = t + body.haptic_reaction_s;
      } else if (colliding || warned) {
        react_at = t + reaction;
      }
      react_pauses = colliding;
    }
    if (react_at >= 0 && t >= react_at) {
      avoid -= body.avoid_step_m;
      if (react_pauses || colliding) paused_until = t + pause;
      ready_at = t + std::min(reaction, body.haptic_reaction_s);
      react_at = -1;
    }

    // Along the path, slower in narrow passages, not at all while pausing.
    if (t >= paused_until) {
      const double gap = Profile(map_.passage, theta);
      const double free_width = std::isfinite(gap) ? gap - 2 * config.tool_radius_m : kInf;
      const double fitts = std::clamp(free_width / body.full_speed_width_m, 0.35, 1.0);
      const double r = Profile(map_.tumour_radius, theta) + Profile(planned, theta);
      theta += speed * (1 + pace_now) * fitts * dt / r;
    }

    // The master: the hand's spring and damper, and the constraint's force.
    hand.Step(aim, aim_velocity, force, dt);
  }
  collisions.Finish(t);
  result.collisions = collisions.collisions();
  result.collision_time_s = collisions.total_time_s();
  result.healthy_removed_pct = cut.healthy_removed_pct();
  result.task_time_s = result.completed ? t : config.time_limit_s;
  if (!volume_errors.empty()) {
    const auto p95 = volume_errors.begin() + static_cast<long>(volume_errors.size() * 95 / 100);
    std::nth_element(volume_errors.begin(), p95, volume_errors.end());
    result.volume_error_p95_m = *p95;
  }
  if (live) {
    const LiveConsole::FollowLatency latency = live->console().FollowLatencyStats();
    result.followed_frames = static_cast<int>(latency.live.count);
    if (latency.live.count > 0) result.volume_latency_p95_s = latency.live.p95_s;
  }
  return result;
}

}  // namespace keepout
