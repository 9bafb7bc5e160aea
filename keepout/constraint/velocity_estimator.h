#pragma once

#include <Eigen/Core>

namespace keepout {

/// The tool velocity for the damping term, from a pose stream that may be slower than the loop
/// (the dVRK publishes at 100 Hz; the loop runs at 1 kHz).
///
/// A naive difference per loop tick spikes: the position jumps once every 10 ticks. This
/// estimator differences only *new* samples, over their own timestamps, and low-pass filters the
/// result (first order, `cutoff_hz`). A gap longer than `max_gap_s` restarts it at zero velocity.
/// Real-time safe: no allocation, no exceptions.
class VelocityEstimator {
 public:
  explicit VelocityEstimator(double cutoff_hz = 30.0, double max_gap_s = 0.05) noexcept
      : cutoff_hz_(cutoff_hz), max_gap_s_(max_gap_s) {}

  /// Feeds the latest sample; a repeated stamp (no new pose this tick) changes nothing. A
  /// non-finite sample or an older stamp resets the estimator.
  void Update(const Eigen::Vector3d& p_C, double stamp_s) noexcept;
  void Reset() noexcept {
    have_sample_ = false;
    v_.setZero();
  }

  const Eigen::Vector3d& velocity() const { return v_; }

 private:
  double cutoff_hz_, max_gap_s_;
  bool have_sample_ = false;
  double last_stamp_s_ = 0;
  Eigen::Vector3d last_p_{0, 0, 0};
  Eigen::Vector3d v_{0, 0, 0};
};

}  // namespace keepout
