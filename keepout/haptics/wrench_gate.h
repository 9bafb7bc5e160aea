#pragma once
// When the wrench stream to the master runs.
//
// On the dVRK every body/servo_cf switches the MTM to effort mode and cancels a running move (the
// teleoperation's alignment of the MTM to the PSM, a script's move_cp), and the arm has no
// timeout: it holds the last wrench until another arrives. A stream of zero wrenches at 1 kHz
// while nothing can be felt takes the arm away from everything else; a stream that stops on a
// non-zero wrench leaves that force standing. So a front end sends the loop's force only while a
// force may be due, and ends every stretch with one zero wrench.

#include <cstdint>

#include "keepout/haptics/samples.h"

namespace keepout {

/// Decides, tick by tick, whether a front end sends the haptic loop's force to the master.
///
/// The stream runs while a force may be due: the loop is engaged (a volume held, the pose
/// trusted: the force can rise on any tick, and a steady stream lets a guard downstream tell a
/// live link from a dead one) or its force is not zero; and only while the master can take it
/// (`master_ready`: the arm enabled and homed, the teleoperation following, as the front end
/// knows). Each end of a stretch sends one zero wrench, so the master never keeps a force that
/// nobody renews. Real-time safe (no allocation, no locks, no I/O, no exceptions); one thread.
class WrenchGate {
 public:
  enum class Send : std::uint8_t {
    kNothing,  ///< send no message: the master keeps the zero wrench it last got (or none)
    kForce,    ///< send the loop's force
    kZero,     ///< the stretch ends: send one zero wrench
  };

  Send Decide(const ForceSample& sample, bool master_ready = true) noexcept {
    const bool force = sample.f_C.x != 0 || sample.f_C.y != 0 || sample.f_C.z != 0;
    const bool due = master_ready && (sample.engaged || force);
    if (due) {
      if (!streaming_) ++stretches_;
      streaming_ = true;
      return Send::kForce;
    }
    if (streaming_) {
      streaming_ = false;
      return Send::kZero;
    }
    return Send::kNothing;
  }

  /// True between a stretch's first force and its closing zero.
  bool streaming() const noexcept { return streaming_; }
  /// How many stretches have begun (each ends with one zero wrench).
  std::uint64_t stretches() const noexcept { return stretches_; }

 private:
  bool streaming_ = false;
  std::uint64_t stretches_ = 0;
};

}  // namespace keepout
