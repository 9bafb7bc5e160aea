#pragma once

// `keepout replay`: a recorded dVRK session run offline through the node's own logic
// (keepout-replay, replay_main.cc, is its program).

#include <cstddef>
#include <functional>
#include <string>

namespace keepout::ros_node {

struct ReplayOptions {
  std::string bag_path;
  std::string config_path;  ///< empty: the node's built-in defaults
  std::string out_csv;
};

struct ReplaySummary {
  std::size_t messages = 0;  ///< input messages replayed
  std::size_t ticks = 0;     ///< haptic ticks (rows written)
  double duration_s = 0;
  double peak_force_N = 0;
  std::size_t areas_armed = 0;
  /// Arm messages the recorder received more than kLateRecordS after their stamps (beyond the
  /// smallest delay of all): it fell behind. They are replayed at their stamps all the same.
  std::size_t late_messages = 0;
  double max_recorder_lag_s = 0;
  /// The pair replayed ("MTMR + PSM1"): a config with both arms replays its first pair only.
  std::string pair;
  std::size_t pairs_skipped = 0;  ///< the config's other pairs, not replayed
};

/// A recorder that receives an arm message later than this after its stamp fell behind.
inline constexpr double kLateRecordS = 0.050;

/// Reads the configured input topics from the bag and feeds them to NodeCore in time order: the
/// arm's messages (poses, gripper, pedals) at their header stamps, moved onto the bag's clock by
/// the smallest receipt - stamp of them all (so the two machines' clocks need not agree, and a
/// recorder that fell behind does not change the forces), the rest (clouds, camera_info, and any
/// message without a stamp) at their receipt times. It steps a HapticController at the
/// configured rate on that clock, as the live node's loop does. It replays one master-tool
/// pair, the config's first (arms[0]); further pairs are counted in pairs_skipped. Writes one CSV
/// row per tick (written atomically):
///   t_s (bag time, s), state, fx_N, fy_N, fz_N (the wrench the node sends, MTM base frame),
///   d_m (signed distance, inf with no surface), scale, fault
/// @throws InputError for a missing or unreadable bag, a bag without the configured pose topic,
///         or a bad config.
ReplaySummary ReplayBag(const ReplayOptions& options,
                        const std::function<void(double fraction)>& progress = {});

}  // namespace keepout::ros_node
