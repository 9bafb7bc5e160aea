#include "apps/desk/desk_session.h"

#include <algorithm>
#include <cstdio>
#include <filesystem>
#include <random>
#include <utility>

#include "keepout/common/atomic_file.h"
#include "keepout/common/error.h"

namespace keepout::apps {

DeskSession::DeskSession(const NephrectomyTask& task, DeskSessionOptions options)
    : task_(task), options_(std::move(options)) {
  if (options_.participant.empty()) throw InputError("--participant: give a name or a number");
  if (!(options_.time_limit_s > 0)) throw InputError("--time-limit: must be above 0 seconds");
  if (options_.repetition < 1) throw InputError("--repetition: must be 1 or more");
  if (options_.protocol) {
    plan_ = ProtocolPlan(options_.seed);
    std::string order;
    for (const PlannedTrial& t : plan_) {
      if (t.training) continue;
      order += (order.empty() ? "" : ", ") + std::string(ModalityName(t.modality));
    }
    messages_.push_back("protocol: training (as long as you need, no row; R ends it), then " +
                        order + " (seed " + std::to_string(options_.seed) + ")");
  } else {
    plan_ = {{.modality = options_.modality, .repetition = options_.repetition}};
  }
  NewTrial();
}

void DeskSession::NewTrial() {
  TrialConfig config;
  config.time_limit_s = planned().training ? options_.training_limit_s : options_.time_limit_s;
  config.tick_s = kTick;
  config.pixel_step = options_.pixel_step;
  trial_ = std::make_unique<DeskTrial>(task_, planned().modality, config);
  row_written_ = false;
}

std::string DeskSession::Label() const {
  const PlannedTrial& t = planned();
  if (t.training) return "training (no row)";
  if (!options_.protocol) {
    return std::string(ModalityName(t.modality)) + " trial, repetition " +
           std::to_string(t.repetition);
  }
  return "trial " + std::to_string(t.order) + " of " + std::to_string(plan_.size() - 1) + ": " +
         ModalityName(t.modality) + ", repetition " + std::to_string(t.repetition);
}

bool DeskSession::done() const {
  return options_.protocol && current_ + 1 == plan_.size() && row_written_;
}

std::string DeskSession::Hint() const {
  if (planned().training && !row_written_) {
    return "training: " + trial_->hint() + " (R: start the test)";
  }
  if (!trial_->finished()) return trial_->hint();
  if (done()) return "the protocol is done: Esc quits; keepout analyze --trials reads the rows";
  if (options_.protocol) {
    const PlannedTrial& next = plan_[current_ + 1];
    return std::string(trial_->Result(0, 1).completed ? "done" : "time is up") +
           ": R starts trial " + std::to_string(next.order) + " of " +
           std::to_string(plan_.size() - 1) + " (" + ModalityName(next.modality) + ")";
  }
  return trial_->hint();
}

void DeskSession::Apply(DeskEvent event) {
  event.t_s = now_s();
  recorded_.push_back(event);
  if (!ApplyDeskEvent(event, &controls_, trial_.get())) return;
  switch (event.kind) {
    case DeskEvent::Kind::kRestart: {
      const bool training = planned().training;
      if (done()) {
        messages_.push_back("the protocol is done: Esc quits");
        break;
      }
      if (row_written_ || training) {
        if (options_.protocol) {
          ++current_;
        } else {
          plan_[current_].repetition += 1;
        }
        messages_.push_back(Label() + ": started");
      } else {
        messages_.push_back(Label() + ": restarted (the unfinished one has no row)");
      }
      controls_.wheel_notches = 0;
      NewTrial();
      break;
    }
    case DeskEvent::Kind::kQuit:
      if (!row_written_ && !planned().training && trial_->View().task_running) {
        messages_.push_back(Label() + ": left unfinished, no row written");
      }
      quit_ = true;
      break;
    default:
      break;
  }
}

void DeskSession::ApplyDue(const std::vector<DeskEvent>& script, std::size_t* next) {
  const double due = now_s() + 0.5 * kTick;
  for (; *next < script.size() && script[*next].t_s <= due && !quit_; ++*next) {
    Apply(script[*next]);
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
    if (planned().training) {
      messages_.push_back("training: finished (no row); R starts the test");
    } else {
      WriteRow(trial_->Result(0, planned().repetition));
    }
    row_written_ = true;
    if (done()) {
      messages_.push_back("protocol done: " + std::to_string(rows_.size()) + " trials" +
                          (options_.record_path.empty()
                               ? std::string(" (no --record: nothing was written)")
                               : " in " + options_.record_path + "; keepout analyze --trials " +
                                     options_.record_path + " --out DIR gives Tables 4.1-4.2"));
    }
  }
}

void DeskSession::WriteRow(const TrialResult& result) {
  TrialRow row;
  row.modality = result.modality;
  row.participant = options_.participant;
  row.repetition = planned().repetition;
  row.source = "person";
  row.order = planned().order;
  row.collisions = result.collisions;
  row.collision_time_s = result.collision_time_s;
  row.healthy_removed_pct = result.healthy_removed_pct;
  row.task_time_s = result.task_time_s;
  row.completed = result.completed;
  rows_.push_back(row);
  char line[256];
  std::snprintf(line, sizeof line,
                "%s: %s: collisions %d (%.2f s), healthy tissue removed %.1f %%, task "
                "time %.1f s%s",
                Label().c_str(), row.participant.c_str(), row.collisions, row.collision_time_s,
                row.healthy_removed_pct, row.task_time_s,
                row.completed ? "" : " (not completed: the time limit)");
  messages_.push_back(line);
  if (options_.record_path.empty()) return;
  AppendTrialsCsv(options_.record_path, row);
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
  while (true) {
    session->ApplyDue(events, &next);
    if (session->quit()) break;
    if (next >= events.size() && (session->trial().finished() || session->now_s() >= end)) break;
    session->Tick();
  }
  return session->rows();
}

}  // namespace keepout::apps
