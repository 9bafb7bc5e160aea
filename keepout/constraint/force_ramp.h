#pragma once

#include <algorithm>

namespace keepout {

/// Fades the force in over `duration_s` after a volume appears (or the loop re-arms) with the
/// tool possibly already inside, so that the hand never meets a step of force.
class ForceRamp {
 public:
  explicit ForceRamp(double duration_s = 0.2) noexcept : duration_s_(duration_s) {}
  void Start(double now_s) noexcept { Start(now_s, duration_s_); }
  /// A ramp of its own length (a shorter blend).
  void Start(double now_s, double duration_s) noexcept {
    start_s_ = now_s;
    running_s_ = duration_s;
  }
  /// How long the ramp still runs at now_s (0 once it is done).
  double Remaining(double now_s) const noexcept {
    return running_s_ > 0 ? std::max(0.0, start_s_ + running_s_ - now_s) : 0.0;
  }
  /// 0 at Start, rising linearly to 1 after the duration.
  double Scale(double now_s) const noexcept {
    if (!(running_s_ > 0)) return 1.0;
    return std::clamp((now_s - start_s_) / running_s_, 0.0, 1.0);
  }

 private:
  double duration_s_;
  double running_s_ = duration_s_;
  double start_s_ = 0;
};

}  // namespace keepout
