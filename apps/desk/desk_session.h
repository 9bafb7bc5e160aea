#pragma once
// `keepout interactive`: a person's session at the desk, one trial after another, as the window
// and the headless replay both run it.

#include <memory>
#include <optional>
#include <string>
#include <vector>

#include "keepout/sim/desk_input.h"
#include "keepout/sim/desk_trial.h"
#include "keepout/study/protocol.h"
#include "keepout/study/trial_table.h"

namespace keepout::apps {

struct DeskSessionOptions {
  std::string participant = "1";
  Modality modality = Modality::kConstrained;
  int repetition = 1;         ///< the first trial's; each restart (R) after a finished one adds 1
  double time_limit_s = 120;  ///< the task's, per trial
  int pixel_step = 1;         ///< TrialConfig::pixel_step: the safety area's solid
  std::string record_path;    ///< trials CSV: each finished trial appends a row (atomically)
  std::string record_input_path;  ///< the session's input events, written at the end
  /// The thesis's protocol (§4.2) for one participant: a free training trial (no row, as long as
  /// it takes: R ends it), then three repetitions of each modality in an order shuffled with
  /// `seed` and recorded (each row's `order`). `modality` and `repetition` are then ignored.
  bool protocol = false;
  unsigned seed = 1;
  double training_limit_s = 3600;
};

/// The session's clock is its ticks (1 ms each): an event applied before tick k is recorded at
/// k·1 ms, and a replay applies it before the same tick, so a recorded session replays exactly.
class DeskSession {
 public:
  static constexpr double kTick = 1e-3;
  DeskSession(const NephrectomyTask& task, DeskSessionOptions options);

  /// An input event, applied before the next tick (its time is taken from the session's clock).
  void Apply(DeskEvent event);
  /// Applies the events of `script` from `*next` on that are due before the next tick (within
  /// half a tick of now_s(): the tick a recording put them on), and moves `*next` past them. It
  /// stops after an Esc.
  void ApplyDue(const std::vector<DeskEvent>& script, std::size_t* next);
  /// One tick of the current trial. A trial that finishes writes its row.
  void Tick();
  /// Seconds since the session began (the clock the recorded events use).
  double now_s() const { return static_cast<double>(ticks_) * kTick; }
  bool quit() const { return quit_; }
  const DeskTrial& trial() const { return *trial_; }
  int repetition() const { return planned().repetition; }
  const DeskSessionOptions& options() const { return options_; }
  /// The trial now: its modality, repetition, order, training.
  const PlannedTrial& planned() const { return plan_[current_]; }
  /// One line for the panel: "trial 2 of 6: unconstrained, repetition 1", "training (no row)".
  std::string Label() const;
  /// What to do next: the trial's hint, or after a finished trial what R does.
  std::string Hint() const;
  /// Every trial of the plan is done (a protocol's last row is written).
  bool done() const;
  const DeskControls& controls() const { return controls_; }
  /// Rows of this session's finished trials.
  const std::vector<TrialRow>& rows() const { return rows_; }
  /// Lines for the terminal since the last call: each change of the console's state ("state:
  /// armed: ..."), a trial's row, a restart.
  std::vector<std::string> TakeMessages();
  /// Writes the recorded input (record_input_path), if asked for. @throws InputError.
  void Finish();

 private:
  void NewTrial();
  void WriteRow(const TrialResult& result);

  const NephrectomyTask& task_;
  DeskSessionOptions options_;
  std::vector<PlannedTrial> plan_;
  std::size_t current_ = 0;
  std::unique_ptr<DeskTrial> trial_;
  DeskControls controls_;
  std::vector<DeskEvent> recorded_;
  std::vector<TrialRow> rows_;
  std::vector<std::string> messages_;
  std::uint64_t ticks_ = 0;
  bool row_written_ = false;
  std::string said_;  // the last state line
  bool quit_ = false;
};

/// Replays an input script through a session without a window, as fast as it computes: the
/// events at their times, then the trial goes on with the controls held until it finishes or
/// `extra_s` after the last event. Returns the session's finished rows.
std::vector<TrialRow> ReplayDesk(DeskSession* session, std::vector<DeskEvent> events,
                                 double extra_s);

}  // namespace keepout::apps
