#pragma once
// The dVRK has no timeout on servo_cf: a network cut, a hang or a SIGKILL of the node that
// streams the force leaves the last wrench applied. keepout_guard runs on the dVRK's own PC,
// relays the stream to the MTM, and zeroes it when the stream stops; this is its decision,
// free of ROS so that it is tested on a simulated clock.
//
// It never forwards a wrench that sat in a queue: after a silence, TCP delivers what it held
// back as a burst (messages microseconds apart), so the relay forwards again only once a fresh
// stream is back, several messages arriving at the stream's own rate.

#include <cmath>
#include <cstdint>

namespace keepout {

struct LinkGuardConfig {
  double silence_s = 0.010;  ///< no message for longer: the stream is dead, zero the master
  int fresh_messages = 5;    ///< consecutive messages at the stream's rate that make it live
  /// Arrival intervals that count as the stream's rate (1 kHz: 1 ms): a burst is faster, a
  /// stutter slower.
  double min_interval_s = 0.0004;
  double max_interval_s = 0.005;
};

/// The relay's state machine. Times are the guard's own clock (the two PCs' clocks need not
/// agree). Not thread-safe: the caller serialises calls. Real-time safe.
class LinkGuard {
 public:
  explicit LinkGuard(const LinkGuardConfig& config = {}) : config_(config) {}

  /// A wrench arrived at `now`; `zero`: it is a zero wrench. Returns whether to forward it.
  bool OnMessage(double now, bool zero) noexcept {
    const double interval = now - last_arrival_;
    last_arrival_ = now;
    if (live_ && interval > config_.silence_s) Die();  // the timer had not seen it yet
    if (!live_) {
      // At the rate: one more fresh message. Faster (a burst of queued ones): no evidence, start
      // over. Slower (after a silence): this one may begin a fresh stream.
      if (interval < config_.min_interval_s)
        fresh_ = 0;
      else
        fresh_ = interval <= config_.max_interval_s ? fresh_ + 1 : 1;
      if (fresh_ < config_.fresh_messages) {
        ++dropped_;
        return false;
      }
      live_ = true;
    }
    forwarded_zero_ = zero;
    return true;
  }

  /// Called often (every millisecond): true once, when a live stream has been silent for more
  /// than silence_s and the master's last forwarded wrench was not zero (publish a zero now).
  bool OnTimer(double now) noexcept {
    if (!live_ || now - last_arrival_ <= config_.silence_s) return false;
    const bool needs_zero = !forwarded_zero_;
    Die();
    if (needs_zero) ++zeros_;
    forwarded_zero_ = true;
    return needs_zero;
  }

  bool live() const noexcept { return live_; }
  std::uint64_t dropped() const noexcept { return dropped_; }  ///< held back (burst, restart)
  std::uint64_t zeros() const noexcept { return zeros_; }      ///< zeros sent on silence

 private:
  void Die() noexcept {
    live_ = false;
    fresh_ = 0;
  }

  LinkGuardConfig config_;
  bool live_ = false;
  bool forwarded_zero_ = true;  // the master starts with nothing applied
  int fresh_ = 0;
  double last_arrival_ = -INFINITY;
  std::uint64_t dropped_ = 0, zeros_ = 0;
};

}  // namespace keepout
