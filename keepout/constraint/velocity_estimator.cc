#include "keepout/constraint/velocity_estimator.h"

#include <cmath>
#include <numbers>

namespace keepout {

void VelocityEstimator::Update(const Eigen::Vector3d& p_C, double stamp_s) noexcept {
  if (!p_C.allFinite() || !std::isfinite(stamp_s)) {
    Reset();
    return;
  }
  if (have_sample_ && stamp_s == last_stamp_s_) return;  // the same pose again
  if (!have_sample_ || stamp_s < last_stamp_s_ || stamp_s - last_stamp_s_ > max_gap_s_) {
    have_sample_ = true;
    last_stamp_s_ = stamp_s;
    last_p_ = p_C;
    v_.setZero();
    return;
  }
  const double dt = stamp_s - last_stamp_s_;
  const Eigen::Vector3d raw = (p_C - last_p_) / dt;
  const double alpha = 1.0 - std::exp(-2.0 * std::numbers::pi * cutoff_hz_ * dt);
  v_ += alpha * (raw - v_);
  last_stamp_s_ = stamp_s;
  last_p_ = p_C;
}

}  // namespace keepout
