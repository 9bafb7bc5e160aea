#pragma once

#include "keepout/haptics/samples.h"

namespace keepout {

struct PoseWatchdogParams {
  double max_age_s = 0.025;  ///< a pose older than this is stale
  int rearm_samples = 3;     ///< fresh samples needed before the force may return
};

/// The haptic loop's guard against a stale or broken pose stream. The thesis's loop trusted
/// whatever pose arrived; the dVRK keeps applying the last wrench it was sent, so a loop that
/// stops updating must bring the force to zero itself.
///
/// Each tick it takes the latest pose's stamp and whether the pose is finite. A zero stamp (no
/// pose yet), a non-finite pose, a stamp that went backwards, or a pose older than max_age is a
/// fault: the scale it returns is 0 from that tick on and Output::fault says which (a pose that cannot be
/// trusted says nothing about where the tool is, so no force is faded out from it). The force
/// comes back only after rearm_samples fresh poses (distinct, good, recent stamps), and
/// then through the caller's ramp-in: `rearmed` says when to start it. Real-time safe.
class PoseWatchdog {
 public:
  explicit PoseWatchdog(const PoseWatchdogParams& params = {}) noexcept : params_(params) {}

  struct Output {
    double scale = 0;      ///< 1 while armed, 0 on every tick of a fault until the re-arm
    bool rearmed = false;  ///< true on the tick the stream became trustworthy again
    PoseFault fault = PoseFault::kNoPose;  ///< kOk while armed, else why not
  };
  Output Tick(double now_s, double stamp_s, bool pose_finite) noexcept;

  bool armed() const noexcept { return armed_; }

 private:
  PoseWatchdogParams params_;
  bool armed_ = false;
  int fresh_ = 0;
  double last_stamp_s_ = 0;
};

}  // namespace keepout
