#pragma once

#include <optional>
#include <string>
#include <string_view>
#include <vector>

#include <Eigen/Core>

#include "keepout/sim/desk_trial.h"

namespace keepout {

/// One input event at the desk, as `keepout interactive` records and replays them.
struct DeskEvent {
  enum class Kind {
    kMove,     ///< the mouse moved to `px` (the endoscope image's pixels)
    kButton,   ///< the left button went down (`down`) or up
    kWheel,    ///< the wheel turned `notches` (positive: up, pressing deeper)
    kClutch,   ///< Space went down (`down`: the clutch pressed) or up
    kPointer,  ///< P
    kClear,    ///< C
    kRestart,  ///< R
    kQuit,     ///< Esc
  };
  double t_s = 0;  ///< seconds since the session began
  Kind kind = Kind::kMove;
  Eigen::Vector2d px{0, 0};
  bool down = false;
  int notches = 0;
  bool operator==(const DeskEvent&) const = default;
};

/// The text format, one event a line, `#` starting a comment:
///
///     # keepout desk input 1
///     0.000 move 320.0 240.0
///     0.500 button down
///     0.900 button up
///     1.000 wheel 2
///     1.100 clutch down
///     1.200 key p        (p, c, r or esc)
///
/// Times are seconds, finite, not negative and never decreasing; positions are finite pixels
/// within ±100000; a wheel turn is a whole number of notches within ±1000.
/// @throws InputError naming the source, the line and what is wrong.
std::vector<DeskEvent> ParseDeskInput(std::string_view text, const std::string& source = "input");
/// Reads a file of that format (at most 64 MiB). @throws InputError naming the file.
std::vector<DeskEvent> ReadDeskInput(const std::string& path);
/// The format above, with its header line; ParseDeskInput reads it back exactly.
std::string FormatDeskInput(const std::vector<DeskEvent>& events);

/// Applies one event to a desk's controls; keys (P, C) go to `trial` when given. R and Esc are
/// the front end's (a new trial, the end): returns true for them and changes nothing.
bool ApplyDeskEvent(const DeskEvent& event, DeskControls* controls, DeskTrial* trial);

/// Plays events into a desk's controls: everything due by a time is applied, in order.
class DeskInputPlayer {
 public:
  explicit DeskInputPlayer(std::vector<DeskEvent> events) : events_(std::move(events)) {}
  /// Applies the events with t_s <= t to `controls`; keys (P, C) go to `trial` when given.
  /// Returns the first R or Esc among them, which ends the trial (the events after it wait for
  /// the next call).
  std::optional<DeskEvent::Kind> PlayUntil(double t, DeskControls* controls, DeskTrial* trial);
  bool done() const { return next_ >= events_.size(); }
  /// The time of the last event (0 with none).
  double end_s() const { return events_.empty() ? 0.0 : events_.back().t_s; }

 private:
  std::vector<DeskEvent> events_;
  std::size_t next_ = 0;
};

}  // namespace keepout
