#include "keepout/haptics/haptic_controller.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <string>

#include "keepout/common/contract.h"
#include "keepout/common/error.h"

namespace keepout {

void ToolShape::Validate(std::string_view where) const {
  const std::string at(where);
  RequireWithin(at + ".jaw_length_m", jaw_length_m, 0.0, 0.064);
  RequireWithin(at + ".tool_radius_m", radius_m, 0.0, 0.02);
  Require(std::isfinite(sample_spacing_m) && sample_spacing_m > 0 &&
              sample_spacing_m >= jaw_length_m / (kMaxSamples - 1),
          at + ".tool_sample_spacing_m",
          "finite, > 0 and give at most " + std::to_string(kMaxSamples) +
              " samples over the jaws (>= " + ShowValue(jaw_length_m / (kMaxSamples - 1)) + ")",
          sample_spacing_m);
}

int ToolShape::samples() const {
  if (!(jaw_length_m > 0)) return 1;
  return std::min(kMaxSamples, 1 + static_cast<int>(std::ceil(jaw_length_m / sample_spacing_m - 1e-9)));
}

void HapticConfig::Validate(std::string_view where) const {
  const std::string at(where);
  law.Validate(where);
  tool.Validate(where);
  RequireWithin(at + ".rate_hz", rate_hz, 10.0, 20000.0);
  RequireAtLeast(at + ".ramp_s", ramp_s, 0);
  RequireAtLeast(at + ".swap_full_jump_N", swap_full_jump_N, 0);
  RequireAbove(at + ".velocity_cutoff_hz", velocity_cutoff_hz, 0);
  RequireAtLeast(at + ".passivity_reserve_J", passivity.reserve_J, 0);
  RequireAbove(at + ".max_pose_age_s", watchdog.max_age_s, 0);
  RequireWithin(at + ".rearm_samples", watchdog.rearm_samples, 1, 1000);
  RequireAbove(at + ".max_camera_pose_age_s", max_camera_pose_age_s, 0);
}

HapticController::HapticController(const HapticConfig& config)
    : config_(config),
      watchdog_(config.watchdog),
      velocity_(config.velocity_cutoff_hz, 2 * config.watchdog.max_age_s),
      ramp_(config.ramp_s),
      passivity_(config.passivity) {
  config_.Validate();
  samples_ = config_.tool.samples();
}

namespace {

// The camera's pose as a rigid transform, if it is usable at now_s: present, finite, a unit
// quaternion, and no older than max_age_s (nor stamped further than that in the future).
bool CameraPose(const CameraSample* camera, double now_s, double max_age_s,
                Eigen::Isometry3d* X_WC) noexcept {
  if (camera == nullptr || !(camera->stamp_s > 0)) return false;
  const Eigen::Quaterniond q = camera->q_WC();
  if (!camera->p_WC.eigen().allFinite() || !q.coeffs().allFinite() ||
      !(std::abs(q.norm() - 1.0) < 1e-3))
    return false;
  if (!(std::abs(now_s - camera->stamp_s) <= max_age_s)) return false;
  *X_WC = camera->X_WC();
  return true;
}

}  // namespace

HapticOutput HapticController::Step(double now_s, const ToolSample& tool_C,
                                    const SafetyVolume* volume,
                                    const CameraSample* camera) noexcept {
  HapticOutput out;
  out.d_m = std::numeric_limits<double>::infinity();
  // With a moving camera everything below is in the patient frame W; without, W is C.
  Eigen::Isometry3d X_WC = Eigen::Isometry3d::Identity();
  const bool camera_ok =
      !config_.track_camera || CameraPose(camera, now_s, config_.max_camera_pose_age_s, &X_WC);
  ToolSample tool = tool_C;  // with track_camera its vectors are in W from here on
  if (config_.track_camera) {
    tool.p_CT = Eigen::Vector3d(X_WC * tool_C.p_CT.eigen());
    tool.axis_C = Eigen::Vector3d(X_WC.linear() * tool_C.axis_C.eigen());
    tool.p_CM = Eigen::Vector3d(X_WC * tool_C.p_CM.eigen());
  }
  const Eigen::Vector3d p = tool.p_CT.eigen();
  const Eigen::Vector3d axis_in = tool.axis_C.eigen();
  const bool axis_ok = !tool.has_axis || (axis_in.allFinite() && axis_in.norm() > 0.5);
  const bool finite =
      p.allFinite() && axis_ok && (!tool.has_master || tool.p_CM.eigen().allFinite());
  const PoseWatchdog::Output guard = watchdog_.Tick(now_s, tool.stamp_s, finite);
  if (finite && camera_ok) {
    velocity_.Update(p, tool.stamp_s);
  } else {
    velocity_.Reset();
  }
  out.fault = guard.fault;
  if (!camera_ok && guard.fault == PoseFault::kOk) out.fault = PoseFault::kCameraStale;
  auto release = [&] {
    // Nothing to push with: zero now, and whatever comes next starts from zero.
    for (int i = 0; i < samples_; ++i) proxies_[i].Reset();
    passivity_.Reset();
    last_volume_ = nullptr;
    last_f_W_.setZero();
    last_target_f_W_.setZero();
    last_swap_s_ = -std::numeric_limits<double>::infinity();
    last_stored_J_ = 0;
    last_blend_ = 0;
    out.scale = 0;
    out.proxy_C = out.contact_C = tool_C.p_CT.eigen();
    return out;
  };
  if (!volume || !finite || !camera_ok || !(guard.scale > 0)) return release();
  out.engaged = true;

  const bool volume_changed = volume != last_volume_;
  const bool swapped = volume_changed && last_volume_ != nullptr;
  if (volume_changed) {
    const bool from_zero = last_volume_ == nullptr;
    blend_from_f_W_ = from_zero ? Eigen::Vector3d::Zero() : last_f_W_;
    blend_from_J_ = from_zero ? 0.0 : last_stored_J_;
    if (from_zero) passivity_.Reset();
    for (int i = 0; i < samples_; ++i) proxies_[i].Reset();
    if (from_zero) ramp_.Start(now_s);  // a swap's blend is started once its step is known
    last_blend_ = 0;
  }
  last_volume_ = volume;

  // The capsule: samples from the tip back along the jaw axis, each with its own proxy.
  Eigen::Vector3d axis = tool.has_axis ? Eigen::Vector3d(axis_in.normalized()) : Eigen::Vector3d(-p);
  if (!tool.has_axis) axis = axis.norm() > 1e-9 ? Eigen::Vector3d(axis.normalized())
                                                : Eigen::Vector3d(0, 0, -1);
  const double offset = config_.law.margin_m + config_.tool.radius_m;
  const double length = config_.tool.jaw_length_m;
  int deepest = 0;
  double depth = 0;
  Eigen::Vector3d deepest_x = p;
  // The depth inside is 1-Lipschitz and the samples are `spacing` apart on a rigid segment: a
  // sample is at least as deep as the one before it, less the spacing. So deep jaws need one
  // query of their depth, not one per sample.
  const double spacing = samples_ > 1 ? length / (samples_ - 1) : 0.0;
  double chained = 0;
  for (int i = 0; i < samples_; ++i) {
    const Eigen::Vector3d x = p + (spacing * i) * axis;
    proxies_[i].Follow(*volume, x, offset, chained);
    chained = std::max(proxies_[i].tool_depth_bound(), chained) - spacing;
    const double di = (proxies_[i].position() - x).norm();
    if (di > depth) {
      depth = di;
      deepest = i;
      deepest_x = x;
    }
  }
  if (depth > 0) {
    out.d_m = -depth;
  } else {
    // The smallest clearance, for the display (the proximity bar, /keepout/distance): never
    // more than the truth (every bound is a lower bound on its sample's clearance), exact in
    // contact, and beyond kReportRange (the overlay's full scale) only a lower bound. A refresh
    // searches with the proxy's slack (a far query costs a few microseconds, not tens), so it is
    // at least kRefreshed of its sample's clearance until its bound has fallen by that slack.
    // Each tick refreshes at most three bounds: the smallest one, and the smallest two of those
    // below kEnough of it (a sample that could be nearer than the accuracy allows). The 11 bounds
    // of jaws that move together fall together: refreshing all that are due in one tick was the
    // tick's tail (80 us); three a tick, the report is within kAccuracy of the truth once the
    // tool has been still for a few ticks, and lags by what it moved in them while it moves.
    constexpr double kReportRange = 0.01;
    constexpr int kExtraRefreshes = 2;
    constexpr double kClearanceSlack = SurfaceProxy::kClearanceSlack;
    constexpr double kAccuracy = 0.9;
    // A refresh is at least 1 - s of its sample's clearance d; once its bound r has fallen by
    // f = s x r, the sample may be up to r / (1 - s) + f r away.
    constexpr double kRefreshed =
        (1 - kClearanceSlack) / (1 / (1 - kClearanceSlack) + kClearanceSlack);  // 0.940
    constexpr double kEnough = (kAccuracy + 0.01) / kRefreshed;  // 0.968: 1 % to spare
    auto refresh = [&](SurfaceProxy& proxy) {
      if (!proxy.clearance_within(kClearanceSlack)) {
        proxy.RefreshClearance(*volume, offset, kClearanceSlack);
      }
    };
    int nearest = 0;
    for (int i = 1; i < samples_; ++i) {
      if (proxies_[i].clearance_bound() < proxies_[nearest].clearance_bound()) nearest = i;
    }
    if (proxies_[nearest].clearance_bound() < kReportRange) {
      refresh(proxies_[nearest]);
      const double enough = std::min(kEnough * proxies_[nearest].clearance_bound(), kReportRange);
      for (int extra = 0; extra < kExtraRefreshes; ++extra) {
        int next = -1;
        for (int i = 0; i < samples_; ++i) {
          const double bound = proxies_[i].clearance_bound();
          if (bound >= enough || proxies_[i].clearance_within(kClearanceSlack)) continue;
          if (next < 0 || bound < proxies_[next].clearance_bound()) next = i;
        }
        if (next < 0) break;
        refresh(proxies_[next]);
      }
    }
    double best = proxies_[0].clearance_bound();
    for (int i = 1; i < samples_; ++i) best = std::min(best, proxies_[i].clearance_bound());
    out.d_m = best;
  }
  out.proxy_C = proxies_[deepest].position();
  out.contact_C = deepest_x;
  if (config_.track_camera) {  // reported where the surgeon sees them: the current camera's frame
    const Eigen::Isometry3d X_CW = X_WC.inverse();
    out.proxy_C = X_CW * out.proxy_C;
    out.contact_C = X_CW * out.contact_C;
  }

  // ṗ_d: how the surface moves where the proxy is (zero for still tissue; the tissue's motion
  // where an area follows it). Asked only in contact: free, there is no force to damp.
  const Eigen::Vector3d v_surface =
      depth > 0 ? volume->SurfaceVelocity(proxies_[deepest].position(), proxies_[deepest].feature())
                : Eigen::Vector3d::Zero();
  out.v_surface_C =
      config_.track_camera ? Eigen::Vector3d(X_WC.linear().transpose() * v_surface) : v_surface;
  const Eigen::Vector3d f_new = ProxyForce(proxies_[deepest].position(), deepest_x,
                                           velocity_.velocity(), config_.law, v_surface);
  const double spring_J = 0.5 * config_.law.kp_N_per_m * depth * depth;
  if (swapped) {  // as long as the step it smooths needs (swap_full_jump_N 0: the whole ramp)
    // The step the swap itself makes: the new volume's law against the old one's, not against
    // the force sent, which may still lag a blend in progress (refreshes at a camera's rate
    // would then each blend longer than the frame, and the force would never reach the law).
    const double step = (f_new - last_target_f_W_).norm();
    const double full = config_.swap_full_jump_N;
    double blend = full > 0 ? config_.ramp_s * std::min(1.0, step / full) : config_.ramp_s;
    // A refresh's step (less than a full jump) is done before the next swap (within 3/4 of the
    // last interval: a camera's frames jitter), so refreshes at a camera's rate never pile their
    // blends up behind the tissue; a blend still running (a new area's, the first ramp) keeps
    // its end: the rest of its step is not rushed.
    if (full > 0 && step < full) blend = std::min(blend, 0.75 * (now_s - last_swap_s_));
    blend = std::max(blend, ramp_.Remaining(now_s));
    ramp_.Start(now_s, blend);
  }
  if (volume_changed) last_swap_s_ = now_s;
  const double s = ramp_.Scale(now_s);
  KEEPOUT_DASSERT(s >= 0 && s <= 1);
  out.scale = s;
  const Eigen::Vector3d f = (1 - s) * blend_from_f_W_ + s * f_new;
  const double stored_J = (1 - s) * blend_from_J_ + s * spring_J;
  // A blend that raises the force with the tool already inside charges the spring without
  // motion: the passivity observer may give that back.
  const double charged_J = std::max(0.0, s - last_blend_) * std::max(0.0, spring_J - blend_from_J_);
  last_blend_ = s;
  const Eigen::Vector3d port = tool.has_master ? tool.p_CM.eigen() : p;
  const Eigen::Vector3d passive = passivity_.Apply(f, port, stored_J, charged_J);
  const double f_norm = f.norm();
  out.passivity_scale = f_norm > 0 ? passive.norm() / f_norm : 1.0;
  const Eigen::Vector3d f_W = passive.allFinite() ? passive : Eigen::Vector3d::Zero();
  // Both ends of the blend are capped and the passivity controller only scales down.
  KEEPOUT_DASSERT(f_W.norm() <= config_.law.f_max_N * (1 + 1e-12));
  last_f_W_ = f_W;  // a blend starts from it in W: on the tissue, however the camera turns
  last_target_f_W_ = f_new;
  last_stored_J_ = stored_J;
  out.f_C = config_.track_camera ? Eigen::Vector3d(X_WC.linear().transpose() * f_W) : f_W;
  return out;
}

}  // namespace keepout
