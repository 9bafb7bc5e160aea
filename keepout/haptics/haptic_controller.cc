#include "keepout/haptics/haptic_controller.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <string>

#include "keepout/common/error.h"

namespace keepout {

void ToolShape::Validate() const {
  if (!std::isfinite(jaw_length_m) || jaw_length_m < 0 || jaw_length_m > 0.064) {
    throw InputError("haptics: tool jaw length must be in [0, 0.064] m, got " +
                     std::to_string(jaw_length_m));
  }
  if (!std::isfinite(radius_m) || radius_m < 0 || radius_m > 0.02) {
    throw InputError("haptics: tool radius must be in [0, 0.02] m, got " +
                     std::to_string(radius_m));
  }
  if (!std::isfinite(sample_spacing_m) || !(sample_spacing_m >= jaw_length_m / (kMaxSamples - 1)) ||
      !(sample_spacing_m > 0)) {
    throw InputError("haptics: tool sample spacing must be > 0 and give at most " +
                     std::to_string(kMaxSamples) + " samples over the jaws, got " +
                     std::to_string(sample_spacing_m) + " m");
  }
}

int ToolShape::samples() const {
  if (!(jaw_length_m > 0)) return 1;
  return std::min(kMaxSamples, 1 + static_cast<int>(std::ceil(jaw_length_m / sample_spacing_m - 1e-9)));
}

void HapticConfig::Validate() const {
  law.Validate();
  tool.Validate();
  if (!(rate_hz >= 10 && rate_hz <= 20000)) {
    throw InputError("haptics: rate " + std::to_string(rate_hz) + " Hz is outside [10, 20000]");
  }
  if (!(ramp_s >= 0) || !std::isfinite(ramp_s)) throw InputError("haptics: ramp must be >= 0 s");
  if (!(velocity_cutoff_hz > 0) || !std::isfinite(velocity_cutoff_hz)) {
    throw InputError("haptics: velocity_cutoff_hz must be finite and > 0, got " +
                     std::to_string(velocity_cutoff_hz));
  }
  if (!(passivity.reserve_J >= 0) || !std::isfinite(passivity.reserve_J)) {
    throw InputError("haptics: the passivity reserve must be finite and >= 0 J");
  }
  if (!(watchdog.max_age_s > 0) || watchdog.rearm_samples < 1) {
    throw InputError("haptics: watchdog needs max_age > 0 and rearm_samples >= 1");
  }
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

HapticOutput HapticController::Step(double now_s, const ToolSample& tool,
                                    const SafetyVolume* volume) noexcept {
  HapticOutput out;
  out.d_m = std::numeric_limits<double>::infinity();
  const Eigen::Vector3d p = tool.p_C();
  const Eigen::Vector3d axis_in = tool.axis_C();
  const bool axis_ok = !tool.has_axis || (axis_in.allFinite() && axis_in.norm() > 0.5);
  const bool finite =
      p.allFinite() && axis_ok && (!tool.has_master || tool.master_C().allFinite());
  const PoseWatchdog::Output guard = watchdog_.Tick(now_s, tool.stamp_s, finite);
  if (finite) {
    velocity_.Update(p, tool.stamp_s);
  } else {
    velocity_.Reset();
  }
  out.fault = watchdog_.fault();
  auto release = [&] {
    // Nothing to push with: zero now, and whatever comes next starts from zero.
    for (int i = 0; i < samples_; ++i) proxies_[i].Reset();
    passivity_.Reset();
    last_volume_ = nullptr;
    last_f_C_.setZero();
    last_stored_J_ = 0;
    last_blend_ = 0;
    out.scale = 0;
    out.proxy_C = out.contact_C = p;
    return out;
  };
  if (!volume || !finite || !(guard.scale > 0)) return release();

  if (volume != last_volume_) {
    const bool from_zero = last_volume_ == nullptr;
    blend_from_f_C_ = from_zero ? Eigen::Vector3d::Zero() : last_f_C_;
    blend_from_J_ = from_zero ? 0.0 : last_stored_J_;
    if (from_zero) passivity_.Reset();
    for (int i = 0; i < samples_; ++i) proxies_[i].Reset();
    ramp_.Start(now_s);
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
  for (int i = 0; i < samples_; ++i) {
    const double along = samples_ > 1 ? length * i / (samples_ - 1) : 0.0;
    const Eigen::Vector3d x = p + along * axis;
    proxies_[i].Follow(*volume, x, offset);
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
    // The smallest clearance: refresh the smallest bound, then any bound below the result (a
    // bound is a lower bound, so a sample whose bound is higher cannot be nearer). A refresh
    // may answer within kClearanceSlack (a far query then costs a few microseconds, not tens),
    // and is made only once the bound has fallen by that share since the last one (the tool
    // moved): the report is never more than the truth and at least 1 - 5 x slack of it (90 %;
    // tested), exact in contact. Beyond kReportRange (the overlay's full scale) the bound itself
    // is reported: a lower bound, so never a tool nearer than it is shown.
    constexpr double kReportRange = 0.01;
    constexpr double kClearanceSlack = 0.02;
    auto refreshed = [&](SurfaceProxy& proxy) {
      return proxy.clearance_within(kClearanceSlack)
                 ? proxy.clearance_bound()
                 : proxy.RefreshClearance(*volume, offset, kClearanceSlack);
    };
    int nearest = 0;
    for (int i = 1; i < samples_; ++i) {
      if (proxies_[i].clearance_bound() < proxies_[nearest].clearance_bound()) nearest = i;
    }
    double best = proxies_[nearest].clearance_bound();
    if (best < kReportRange) {
      best = refreshed(proxies_[nearest]);
      for (int i = 0; i < samples_; ++i) {
        if (i == nearest || proxies_[i].clearance_bound() >= best) continue;
        best = std::min(best, refreshed(proxies_[i]));
      }
    }
    out.d_m = best;
  }
  out.proxy_C = proxies_[deepest].position();
  out.contact_C = deepest_x;

  const Eigen::Vector3d f_new =
      ProxyForce(out.proxy_C, deepest_x, velocity_.velocity(), config_.law);
  const double spring_J = 0.5 * config_.law.kp_N_per_m * depth * depth;
  const double s = ramp_.Scale(now_s);
  out.scale = s;
  const Eigen::Vector3d f = (1 - s) * blend_from_f_C_ + s * f_new;
  const double stored_J = (1 - s) * blend_from_J_ + s * spring_J;
  // A blend that raises the force with the tool already inside charges the spring without
  // motion: the passivity observer may give that back.
  const double charged_J = std::max(0.0, s - last_blend_) * std::max(0.0, spring_J - blend_from_J_);
  last_blend_ = s;
  const Eigen::Vector3d port = tool.has_master ? tool.master_C() : p;
  const Eigen::Vector3d passive = passivity_.Apply(f, port, stored_J, charged_J);
  const double f_norm = f.norm();
  out.passivity_scale = f_norm > 0 ? passive.norm() / f_norm : 1.0;
  out.f_C = passive.allFinite() ? passive : Eigen::Vector3d::Zero();
  last_f_C_ = out.f_C;
  last_stored_J_ = stored_J;
  return out;
}

}  // namespace keepout
