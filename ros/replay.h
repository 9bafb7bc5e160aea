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
};

/// Reads the configured input topics from the bag in recorded order, feeds them to NodeCore at
/// their recording times, and steps a HapticController at the configured rate in bag time, as
/// the live node's loop does. Writes one CSV row per tick (written atomically):
///   t_s (bag time, s), state, fx_N, fy_N, fz_N (the wrench the node sends, MTM base frame),
///   d_m (signed distance, inf with no surface), scale, fault
/// @throws InputError for a missing or unreadable bag, a bag without the configured pose topic,
///         or a bad config.
ReplaySummary ReplayBag(const ReplayOptions& options,
                        const std::function<void(double fraction)>& progress = {});

}  // namespace keepout::ros_node
