#pragma once

// Which of a front end's streams have gone quiet. A subscription that never receives anything is
// the commonest set-up mistake on a robot network (a wrong topic name, a message type that does
// not match the publisher's, a ROS_IP the other machine cannot reach), and the middleware says
// nothing about it: the console names the silent stream instead.

#include <atomic>
#include <cstddef>
#include <memory>
#include <string>
#include <vector>

namespace keepout {

/// The last arrival of each watched stream. Heard() is lock-free (any thread, the pose path
/// included); Silent() and Describe() may run on another thread concurrently.
class InputWatch {
 public:
  /// @param names what each stream is called (its topic); @param start_s the clock's time now: a
  ///        stream that never speaks is silent from start_s + silent_after_s on.
  /// @throws InputError if silent_after_s is not positive and finite.
  InputWatch(std::vector<std::string> names, double silent_after_s, double start_s);

  /// Stream i delivered a message at time t.
  void Heard(std::size_t i, double t) noexcept {
    if (i < count_) last_[i].store(t, std::memory_order_relaxed);
  }
  /// The streams with no message for more than silent_after_s at time now, in the given order.
  std::vector<std::string> Silent(double now) const;
  /// For the state line: "" when none is silent, else e.g. "silent for 2 s: /PSM1/measured_cp
  /// (check the topic's name and message type, and ROS_IP on both machines)".
  std::string Describe(double now) const;
  double silent_after_s() const { return silent_after_s_; }

 private:
  std::vector<std::string> names_;
  std::size_t count_;
  std::unique_ptr<std::atomic<double>[]> last_;
  double silent_after_s_;
};

}  // namespace keepout
