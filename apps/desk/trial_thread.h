#pragma once
// The desk's trial on its own 1 kHz thread: the window sends it input events and takes its
// latest view; the trial's thread never waits for the window.

#include <atomic>
#include <chrono>
#include <cstdint>
#include <mutex>
#include <string>
#include <thread>
#include <utility>
#include <vector>

#include "apps/desk/desk_session.h"

namespace keepout::apps {

/// What the trial's thread hands the window: its latest view, and what it said.
struct Snapshot {
  DeskView view;
  std::uint64_t tick = 0;  // the session's ticks when the view was taken
  std::string label, hint;
  Modality modality = Modality::kConstrained;
  bool quit = false;
  std::vector<std::string> messages;
};

// The window's side of the trial's thread: events in, snapshots out. The trial's thread holds
// the inbox's lock only to swap it for an empty one, and leaves its snapshot with try_lock (a
// window busy copying one is skipped, not waited for).
class TrialThread {
 public:
  using Clock = std::chrono::steady_clock;
  /// Starts the thread; `script` is played into the session on the ticks its events name.
  TrialThread(DeskSession* session, std::vector<DeskEvent> script)
      : session_(session), script_(std::move(script)), thread_([this] { Run(); }) {}
  ~TrialThread() {
    stop_ = true;
    thread_.join();
  }
  void Send(const DeskEvent& event, Clock::time_point arrived) {
    std::lock_guard<std::mutex> lock(inbox_mutex_);
    inbox_.push_back({event, arrived});
  }
  // The latest snapshot (its messages are handed over once).
  Snapshot Take() {
    std::lock_guard<std::mutex> lock(out_mutex_);
    Snapshot s = out_;
    out_.messages.clear();
    return s;
  }
  // When each move event reached the window and the tick it was applied on.
  std::vector<std::pair<Clock::time_point, std::uint64_t>> TakeApplied() {
    std::lock_guard<std::mutex> lock(out_mutex_);
    return std::exchange(applied_, {});
  }

 private:
  struct Pending {
    DeskEvent event;
    Clock::time_point arrived;
  };
  void Run();

  DeskSession* session_;
  std::vector<DeskEvent> script_;
  std::size_t next_scripted_ = 0;
  std::atomic<bool> stop_{false};
  std::mutex inbox_mutex_, out_mutex_;
  std::vector<Pending> inbox_;
  Snapshot out_;
  std::vector<std::pair<Clock::time_point, std::uint64_t>> applied_;
  std::thread thread_;  // last: it starts with everything above in place
};

}  // namespace keepout::apps
