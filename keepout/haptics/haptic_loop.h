#pragma once

#include <semaphore.h>

#include <array>
#include <atomic>
#include <cstdint>
#include <memory>
#include <mutex>
#include <thread>
#include <vector>

#include "keepout/haptics/haptic_controller.h"
#include "keepout/haptics/latest_value_slot.h"

namespace keepout {

/// Timing of the loop, from a lock-free histogram the loop fills.
struct LoopStats {
  std::uint64_t ticks = 0;
  std::uint64_t overruns = 0;  ///< ticks that started more than a period late
  /// Ticks woken by an arriving pose (HapticConfig::tick_on_pose), included in `ticks`; the
  /// period and its error are measured between two clock ticks in a row only.
  std::uint64_t pose_ticks = 0;
  double nominal_period_us = 0;
  /// Time between the starts of successive ticks (1 us bins).
  double period_p50_us = 0, period_p99_us = 0, period_p999_us = 0, period_max_us = 0;
  /// |period − nominal|: how far a tick strayed from its slot.
  double period_error_p999_us = 0, period_error_max_us = 0;
  /// The work of one tick (read the pose, query the volume, the force law, publish).
  double step_p50_us = 0, step_p99_us = 0, step_p999_us = 0, step_max_us = 0;
  bool realtime_priority = false;  ///< whether SCHED_FIFO was granted (when requested)
};

/// The haptic thread (thesis §3.4 "HapticsThread", DESIGN §2): a HapticController ticking at
/// config.rate_hz on absolute-time sleeps, one for each master-tool pair (`arms`, at most
/// kMaxArms: the dVRK's two). Every pair has its own tool slot, watchdog, jaws and force, held
/// against the one shared volume in the same tick; a fault on one pair zeroes that pair only.
///
/// Inputs arrive through lock-free slots (SetTool, SetCamera) and an atomically swapped volume
/// (SetVolume). Inside the loop: no allocation, no locks shared with other threads, no I/O. A
/// volume is handed over with a hazard-pointer handshake and freed by SetVolume's caller, never by
/// the loop. Each tick's force goes to `sink` (called on the loop thread, so it must be real-time
/// safe itself) and to a slot that LatestForce() reads. Tool stamps must be in Now()'s clock.
class HapticLoop {
 public:
  static constexpr std::size_t kMaxArms = 2;
  /// `sink` (may be null) gets every tick's sample on the loop thread, one per pair in pair
  /// order; it must outlive the loop.
  /// @throws InputError for a bad configuration or a number of arms outside 1..kMaxArms.
  explicit HapticLoop(const HapticConfig& config, bool request_realtime = true,
                      ForceSink* sink = nullptr, std::size_t arms = 1);
  ~HapticLoop();
  HapticLoop(const HapticLoop&) = delete;
  HapticLoop& operator=(const HapticLoop&) = delete;

  /// Starts the thread (a no-op if running).
  void Start();
  /// Stops and joins it (a no-op if stopped). The last force it sent is zero.
  void Stop();

  /// The latest pose of tool `tool.arm` (any thread; one writer per pair). A pair the loop does
  /// not have is ignored.
  /// With HapticConfig::tick_on_pose it also wakes the loop for a tick (sem_post: lock-free).
  void SetTool(const ToolSample& tool) noexcept {
    if (tool.arm >= arms_) return;
    tools_[tool.arm].Write(tool);
    if (config_.tick_on_pose) Wake();
  }
  /// The camera's latest pose in the patient frame (any thread; one writer): read each tick
  /// when the loop follows a moving camera (HapticConfig::track_camera).
  void SetCamera(const CameraSample& camera) noexcept { camera_.Write(camera); }
  /// A new safety volume, or null for none (any non-loop thread).
  void SetVolume(std::shared_ptr<const SafetyVolume> volume);

  /// Pair `arm`'s latest sample (false: none yet, or no such pair).
  bool LatestForce(ForceSample* out, std::size_t arm = 0) const noexcept {
    return arm < arms_ && outputs_[arm].Read(out);
  }
  std::size_t arms() const noexcept { return arms_; }
  LoopStats Stats() const;

  /// The loop's clock (CLOCK_MONOTONIC), seconds.
  static double Now() noexcept;

 private:
  void Run() noexcept;
  void Wake() noexcept;
  // Sleeps until deadline_ns, or (tick_on_pose) until a pose wakes it, then no earlier than
  // earliest_ns. True when a pose woke it.
  bool WaitForTick(std::int64_t deadline_ns, std::int64_t earliest_ns) noexcept;
  const SafetyVolume* AcquireVolume() noexcept;

  static constexpr std::size_t kBins = 20000;  // period histogram, 1 us bins up to 20 ms
  HapticConfig config_;
  bool request_realtime_;
  ForceSink* sink_;
  std::size_t arms_;
  std::array<HapticController, kMaxArms> controllers_;
  std::array<LatestValueSlot<ToolSample>, kMaxArms> tools_;
  LatestValueSlot<CameraSample> camera_;
  std::array<LatestValueSlot<ForceSample>, kMaxArms> outputs_;

  std::atomic<const SafetyVolume*> volume_{nullptr};
  std::atomic<const SafetyVolume*> in_use_{nullptr};  // the loop's hazard pointer
  std::mutex keep_mutex_;                             // non-loop threads only
  std::vector<std::shared_ptr<const SafetyVolume>> keep_;

  std::atomic<bool> running_{false};
  sem_t wake_;                             // posted by SetTool (tick_on_pose) and Stop
  std::atomic<bool> wake_pending_{false};  // one post per wake, however many poses
  std::thread thread_;
  std::array<std::atomic<std::uint32_t>, kBins> histogram_{};
  std::array<std::atomic<std::uint32_t>, kBins> step_histogram_{};
  std::atomic<std::uint64_t> ticks_{0}, overruns_{0}, pose_ticks_{0};
  std::atomic<std::int64_t> max_period_ns_{0}, min_period_ns_{INT64_MAX}, max_step_ns_{0};
  std::atomic<bool> realtime_{false};
};

}  // namespace keepout
