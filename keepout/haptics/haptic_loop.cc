#include "keepout/haptics/haptic_loop.h"

#include <pthread.h>
#include <sched.h>
#include <time.h>

#include <algorithm>
#include <cerrno>
#include <cmath>
#include <cstdint>
#include <string>
#include <vector>

#include "keepout/common/error.h"

namespace keepout {
namespace {

std::int64_t MonotonicNs() noexcept {
  timespec ts;
  clock_gettime(CLOCK_MONOTONIC, &ts);
  return static_cast<std::int64_t>(ts.tv_sec) * 1'000'000'000 + ts.tv_nsec;
}

timespec ToTimespec(std::int64_t ns) noexcept {
  timespec ts;
  ts.tv_sec = static_cast<time_t>(ns / 1'000'000'000);
  ts.tv_nsec = static_cast<long>(ns % 1'000'000'000);
  return ts;
}

void SleepUntil(std::int64_t deadline_ns) noexcept {
  const timespec ts = ToTimespec(deadline_ns);
  while (clock_nanosleep(CLOCK_MONOTONIC, TIMER_ABSTIME, &ts, nullptr) == EINTR) {
  }
}

}  // namespace

double HapticLoop::Now() noexcept { return static_cast<double>(MonotonicNs()) * 1e-9; }

HapticLoop::HapticLoop(const HapticConfig& config, bool request_realtime, ForceSink* sink,
                       std::size_t arms)
    : config_(config),
      request_realtime_(request_realtime),
      sink_(sink),
      arms_(arms),
      controllers_{HapticController(config), HapticController(config)} {
  static_assert(kMaxArms == 2, "controllers_ is initialised for two pairs");
  if (arms < 1 || arms > kMaxArms)
    throw InputError("the haptic loop holds 1 to " + std::to_string(kMaxArms) +
                     " master-tool pairs, not " + std::to_string(arms));
  sem_init(&wake_, 0, 0);
}

HapticLoop::~HapticLoop() {
  Stop();
  sem_destroy(&wake_);
}

void HapticLoop::Wake() noexcept {
  // One post per wake: the loop clears the flag when it wakes, so a burst of poses between two
  // ticks is one tick on the latest, and the semaphore's count never grows while it is stopped.
  if (!wake_pending_.exchange(true, std::memory_order_acq_rel)) sem_post(&wake_);
}

bool HapticLoop::WaitForTick(std::int64_t deadline_ns, std::int64_t earliest_ns) noexcept {
  if (!config_.tick_on_pose) {
    SleepUntil(deadline_ns);
    return false;
  }
  const timespec ts = ToTimespec(deadline_ns);
  bool woken = true;
  while (sem_clockwait(&wake_, CLOCK_MONOTONIC, &ts) != 0) {
    if (errno != EINTR) {  // ETIMEDOUT: the clock's tick
      woken = false;
      break;
    }
  }
  // Cleared before the tick reads the pose: a pose written after this posts again. An exchange,
  // so that it acquires the writes of every SetTool whose post it absorbed.
  if (woken) wake_pending_.exchange(false, std::memory_order_acq_rel);
  // The floor holds for every tick (a clock tick after a late one too).
  if (MonotonicNs() < earliest_ns) SleepUntil(earliest_ns);
  return woken;
}

void HapticLoop::Start() {
  if (running_.exchange(true)) return;
  thread_ = std::thread([this] { Run(); });
}

void HapticLoop::Stop() {
  if (!running_.exchange(false)) return;
  if (config_.tick_on_pose) Wake();  // not a period later
  thread_.join();
}

void HapticLoop::SetVolume(std::shared_ptr<const SafetyVolume> volume) {
  const std::lock_guard<std::mutex> lock(keep_mutex_);
  const SafetyVolume* raw = volume.get();
  if (volume) keep_.push_back(std::move(volume));
  volume_.store(raw, std::memory_order_seq_cst);
  // Free what neither the loop holds (its hazard pointer) nor is current.
  const SafetyVolume* held = in_use_.load(std::memory_order_seq_cst);
  keep_.erase(std::remove_if(keep_.begin(), keep_.end(),
                             [&](const std::shared_ptr<const SafetyVolume>& v) {
                               return v.get() != raw && v.get() != held;
                             }),
              keep_.end());
}

const SafetyVolume* HapticLoop::AcquireVolume() noexcept {
  // Hazard pointer: publish what we are about to use, then check that it is still current; if
  // SetVolume swapped in between, try again. SetVolume reads in_use_ after storing volume_, so a
  // volume is only ever freed when the loop cannot be holding it.
  const SafetyVolume* volume = volume_.load(std::memory_order_seq_cst);
  while (true) {
    in_use_.store(volume, std::memory_order_seq_cst);
    const SafetyVolume* again = volume_.load(std::memory_order_seq_cst);
    if (again == volume) return volume;
    volume = again;
  }
}

void HapticLoop::Run() noexcept {
  if (request_realtime_) {
    sched_param param{};
    param.sched_priority = std::min(80, sched_get_priority_max(SCHED_FIFO));
    realtime_.store(pthread_setschedparam(pthread_self(), SCHED_FIFO, &param) == 0);
  }
  const std::int64_t period_ns = static_cast<std::int64_t>(std::llround(1e9 / config_.rate_hz));
  // tick_on_pose: ticks at least half a period apart (at most 2 × rate_hz), which keeps the
  // wrench stream inside keepout_guard's idea of its rate (LinkGuardConfig::min_interval_s).
  const std::int64_t min_gap_ns = period_ns / 2;
  std::int64_t deadline = MonotonicNs();
  std::int64_t last = 0;
  bool pose_tick = false;       // this tick was woken by a pose, not the clock
  bool last_pose_tick = false;  // and the one before
  std::array<ToolSample, kMaxArms> tools{};
  CameraSample camera;  // stamp 0 until the first: no camera pose
  std::array<ForceSample, kMaxArms> samples{};
  while (running_.load(std::memory_order_acquire)) {
    const std::int64_t now_ns = MonotonicNs();
    if (pose_tick) pose_ticks_.fetch_add(1, std::memory_order_relaxed);
    // The clock's period is measured between two clock ticks in a row: the interval after a
    // pose tick is the re-phase's 1.5 periods, not jitter.
    if (last != 0 && !pose_tick && !last_pose_tick) {
      const std::int64_t period = now_ns - last;
      const std::size_t bin = std::min<std::size_t>(
          kBins - 1, static_cast<std::size_t>(std::max<std::int64_t>(0, period) / 1000));
      histogram_[bin].fetch_add(1, std::memory_order_relaxed);
      if (period > max_period_ns_.load(std::memory_order_relaxed))
        max_period_ns_.store(period, std::memory_order_relaxed);
      if (period < min_period_ns_.load(std::memory_order_relaxed))
        min_period_ns_.store(period, std::memory_order_relaxed);
    }
    last = now_ns;
    last_pose_tick = pose_tick;
    ticks_.fetch_add(1, std::memory_order_relaxed);

    if (config_.track_camera) camera_.Read(&camera);  // a failed read leaves the last, aging
    const SafetyVolume* volume = AcquireVolume();
    const double now_s = static_cast<double>(now_ns) * 1e-9;
    for (std::size_t arm = 0; arm < arms_; ++arm) {
      // On failure (a write in progress) the previous sample stands; its stamp ages.
      tools_[arm].Read(&tools[arm]);
      tools[arm].arm = static_cast<std::uint8_t>(arm);
      const HapticOutput out = controllers_[arm].Step(now_s, tools[arm], volume, &camera);
      samples[arm] = {now_s,
                      out.f_C,
                      out.d_m,
                      out.scale,
                      out.fault,
                      out.engaged,
                      static_cast<std::uint8_t>(arm)};
      outputs_[arm].Write(samples[arm]);
      if (sink_) sink_->OnForce(samples[arm]);
    }
    const std::int64_t step_ns = MonotonicNs() - now_ns;
    step_histogram_[std::min<std::size_t>(kBins - 1, static_cast<std::size_t>(step_ns / 1000))]
        .fetch_add(1, std::memory_order_relaxed);
    if (step_ns > max_step_ns_.load(std::memory_order_relaxed))
      max_step_ns_.store(step_ns, std::memory_order_relaxed);

    if (pose_tick) {
      // The clock re-phases to the pose, and leaves half a period of grace for the next one: a
      // stream at the clock's own rate then drives the loop alone, its jitter included, instead
      // of a clock tick landing just before each late pose and holding it to the floor.
      deadline = now_ns + period_ns + period_ns / 2;
    } else {
      deadline += period_ns;
      if (MonotonicNs() > deadline + period_ns) {  // more than a period late: skip, do not burst
        overruns_.fetch_add(1, std::memory_order_relaxed);
        deadline = MonotonicNs() + period_ns;
      }
    }
    pose_tick = WaitForTick(deadline, now_ns + min_gap_ns);
  }
  // Leave the masters without force.
  const double stop_s = Now();
  for (std::size_t arm = 0; arm < arms_; ++arm) {
    samples[arm] = {stop_s,
                    Vec3{},
                    samples[arm].d_m,
                    0,
                    PoseFault::kStopped,
                    false,
                    static_cast<std::uint8_t>(arm)};
    outputs_[arm].Write(samples[arm]);
    if (sink_) sink_->OnForce(samples[arm]);
  }
  in_use_.store(nullptr, std::memory_order_seq_cst);
}

namespace {

// The q-quantile of a 1 us-bin histogram, at the bin's centre.
double Percentile(const std::vector<std::uint64_t>& counts, double q) {
  std::uint64_t total = 0;
  for (const std::uint64_t n : counts) total += n;
  if (total == 0) return 0.0;
  const auto target = static_cast<std::uint64_t>(std::ceil(q * static_cast<double>(total)));
  std::uint64_t seen = 0;
  for (std::size_t i = 0; i < counts.size(); ++i) {
    seen += counts[i];
    if (seen >= std::max<std::uint64_t>(target, 1)) return static_cast<double>(i) + 0.5;
  }
  return static_cast<double>(counts.size());
}

}  // namespace

LoopStats HapticLoop::Stats() const {
  LoopStats stats;
  stats.ticks = ticks_.load(std::memory_order_relaxed);
  stats.overruns = overruns_.load(std::memory_order_relaxed);
  stats.pose_ticks = pose_ticks_.load(std::memory_order_relaxed);
  stats.nominal_period_us = 1e6 / config_.rate_hz;
  stats.period_max_us = static_cast<double>(max_period_ns_.load(std::memory_order_relaxed)) * 1e-3;
  stats.step_max_us = static_cast<double>(max_step_ns_.load(std::memory_order_relaxed)) * 1e-3;
  stats.realtime_priority = realtime_.load();
  std::vector<std::uint64_t> periods(kBins), steps(kBins), errors(kBins, 0);
  const auto nominal = static_cast<std::size_t>(std::llround(stats.nominal_period_us));
  for (std::size_t i = 0; i < kBins; ++i) {
    periods[i] = histogram_[i].load(std::memory_order_relaxed);
    steps[i] = step_histogram_[i].load(std::memory_order_relaxed);
    // Clamped: below 50 Hz the nominal period itself is past the last bin.
    errors[std::min(kBins - 1, i > nominal ? i - nominal : nominal - i)] += periods[i];
  }
  stats.period_p50_us = Percentile(periods, 0.5);
  stats.period_p99_us = Percentile(periods, 0.99);
  stats.period_p999_us = Percentile(periods, 0.999);
  stats.step_p50_us = Percentile(steps, 0.5);
  stats.step_p99_us = Percentile(steps, 0.99);
  stats.step_p999_us = Percentile(steps, 0.999);
  // Bins hold whole microseconds: the error's percentile is as coarse; its max is exact.
  stats.period_error_p999_us = std::max(0.0, Percentile(errors, 0.999) - 0.5);
  const std::int64_t min_ns = min_period_ns_.load(std::memory_order_relaxed);
  if (stats.ticks > 1 && min_ns != INT64_MAX) {
    const double nominal_ns = 1e9 / config_.rate_hz;
    stats.period_error_max_us =
        std::max(stats.period_max_us * 1e3 - nominal_ns, nominal_ns - static_cast<double>(min_ns)) *
        1e-3;
  }
  return stats;
}

}  // namespace keepout
