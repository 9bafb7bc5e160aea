#include "apps/desk/desk_session.h"

#include <algorithm>
#include <cstdio>
#include <filesystem>
#include <utility>

#include "keepout/common/atomic_file.h"
#include "keepout/common/error.h"

namespace keepout::apps {

DeskSession::DeskSession(const NephrectomyTask& task, DeskSessionOptions options)
    : task_(task), options_(std::move(options)), repetition_(options_.repetition) {
  if (options_.participant.empty()) throw InputError("--participant: give a name or a number");
  if (!(options_.time_limit_s > 0)) throw InputError("--time-limit: must be above 0 seconds");
  NewTrial();
}

void DeskSession::NewTrial() {
  TrialConfig config;
  config.time_limit_s = options_.time_limit_s;
  config.tick_s = kTick;
  trial_ = std::make_unique<DeskTrial>(task_, options_.modality, config);
  row_written_ = false;
}

void DeskSession::Apply(DeskEvent event) {
  event.t_s = now_s();
  recorded_.push_back(event);
  if (!ApplyDeskEvent(event, &controls_, trial_.get())) return;
  switch (event.kind) {
    case DeskEvent::Kind::kRestart:
      if (row_written_) ++repetition_;
      messages_.push_back(row_written_ ? "trial " + std::to_string(repetition_) + ": restarted"
                                       : "trial " + std::to_string(repetition_) +
                                             ": restarted (the unfinished one has no row)");
      controls_.wheel_notches = 0;
      NewTrial();
      break;
    case DeskEvent::Kind::kQuit:
      if (!row_written_ && trial_->View().task_running) {
        messages_.push_back("trial " + std::to_string(repetition_) +
                            ": left unfinished, no row written");
      }
      quit_ = true;
      break;
    default:
      break;
  }
}

void DeskSession::Tick() {
  ++ticks_;
  if (quit_) return;
  trial_->Tick(controls_);
  std::string line =
      std::string("state: ") + ConsoleStateName(trial_->state()) + ": " + trial_->reason();
  if (line != said_) {
    messages_.push_back(line);
    said_ = std::move(line);
  }
  if (trial_->finished() && !row_written_) {
    WriteRow(trial_->Result(0, repetition_));
    row_written_ = true;
  }
}

void DeskSession::WriteRow(const TrialResult& result) {
  TrialRow row;
  row.modality = result.modality;
  row.participant = options_.participant;
  row.repetition = repetition_;
  row.collisions = result.collisions;
  row.collision_time_s = result.collision_time_s;
  row.healthy_removed_pct = result.healthy_removed_pct;
  row.task_time_s = result.task_time_s;
  row.completed = result.completed;
  rows_.push_back(row);
  char line[256];
  std::snprintf(line, sizeof line,
                "trial %d: %s, %s: collisions %d (%.2f s), healthy tissue removed %.1f %%, task "
                "time %.1f s%s",
                repetition_, ModalityName(row.modality), row.participant.c_str(), row.collisions,
                row.collision_time_s, row.healthy_removed_pct, row.task_time_s,
                row.completed ? "" : " (not completed: the time limit)");
  messages_.push_back(line);
  if (options_.record_path.empty()) return;
  std::vector<TrialRow> rows;
  if (std::filesystem::exists(options_.record_path)) rows = ReadTrialsCsv(options_.record_path);
  rows.push_back(row);
  WriteTrialsCsv(options_.record_path, rows);
  messages_.push_back("  appended to " + options_.record_path);
}

std::vector<std::string> DeskSession::TakeMessages() { return std::exchange(messages_, {}); }

void DeskSession::Finish() {
  if (options_.record_input_path.empty()) return;
  WriteFileAtomically(options_.record_input_path, FormatDeskInput(recorded_));
  messages_.push_back("input recorded to " + options_.record_input_path + " (" +
                      std::to_string(recorded_.size()) + " events)");
}

std::vector<TrialRow> ReplayDesk(DeskSession* session, std::vector<DeskEvent> events,
                                 double extra_s) {
  std::size_t next = 0;
  const double end = (events.empty() ? 0.0 : events.back().t_s) + extra_s;
  while (!session->quit()) {
    // The events due before this tick, at the tick the recording put them on.
    const double now = session->now_s();
    for (; next < events.size() && events[next].t_s <= now + 0.5 * DeskSession::kTick; ++next) {
      session->Apply(events[next]);
      if (session->quit()) break;
    }
    if (session->quit()) break;
    if (next >= events.size() && (session->trial().finished() || now >= end)) break;
    session->Tick();
  }
  return session->rows();
}

}  // namespace keepout::apps
