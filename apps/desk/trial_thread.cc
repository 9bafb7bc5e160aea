#include "apps/desk/trial_thread.h"

#include <cmath>

namespace keepout::apps {

void TrialThread::Run() {
  auto next = Clock::now();
  std::vector<Pending> batch;
  std::vector<std::string> messages;
  std::vector<std::pair<Clock::time_point, std::uint64_t>> applied;
  auto last_publish = Clock::now() - std::chrono::seconds(1);
  while (!stop_ && !session_->quit()) {
    std::this_thread::sleep_until(next);
    next += std::chrono::microseconds(1000);
    // Behind by more than 50 ticks (the machine was busy): skip ahead rather than run fast.
    if (Clock::now() - next > std::chrono::milliseconds(50)) next = Clock::now();
    {
      std::lock_guard<std::mutex> lock(inbox_mutex_);
      batch.swap(inbox_);
    }
    const bool fresh = !batch.empty();
    for (const Pending& p : batch) {
      session_->Apply(p.event);
      if (p.event.kind == DeskEvent::Kind::kMove) {
        applied.emplace_back(p.arrived, static_cast<std::uint64_t>(
                                            std::llround(session_->now_s() / DeskSession::kTick)));
      }
    }
    batch.clear();
    session_->ApplyDue(script_, &next_scripted_);
    session_->Tick();
    for (std::string& m : session_->TakeMessages()) messages.push_back(std::move(m));
    const auto now = Clock::now();
    // A fresh input is published on its own tick, so the window's next frame shows it.
    if (!fresh && now - last_publish < std::chrono::milliseconds(8) && !session_->quit()) {
      continue;
    }
    std::unique_lock<std::mutex> lock(out_mutex_, std::try_to_lock);
    if (!lock.owns_lock()) continue;
    last_publish = now;
    out_.view = session_->trial().View();
    out_.tick = static_cast<std::uint64_t>(std::llround(session_->now_s() / DeskSession::kTick));
    out_.label = session_->Label();
    out_.hint = session_->Hint();
    out_.modality = session_->planned().modality;
    out_.quit = session_->quit();
    for (std::string& m : messages) out_.messages.push_back(std::move(m));
    messages.clear();
    for (auto& a : applied) applied_.push_back(a);
    applied.clear();
  }
  std::lock_guard<std::mutex> lock(out_mutex_);
  out_.quit = true;
  for (std::string& m : session_->TakeMessages()) messages.push_back(std::move(m));
  for (std::string& m : messages) out_.messages.push_back(std::move(m));
}

}  // namespace keepout::apps
