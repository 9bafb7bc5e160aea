#include "keepout/console/input_watch.h"

#include <cmath>
#include <sstream>

#include "keepout/common/contract.h"
#include "keepout/common/error.h"

namespace keepout {

InputWatch::InputWatch(std::vector<std::string> names, double silent_after_s, double start_s)
    : names_(std::move(names)),
      count_(names_.size()),
      last_(std::make_unique<std::atomic<double>[]>(count_)),
      silent_after_s_(silent_after_s) {
  RequireAbove("the silence threshold (s)", silent_after_s, 0);
  for (std::size_t i = 0; i < count_; ++i) last_[i].store(start_s, std::memory_order_relaxed);
}

std::vector<std::string> InputWatch::Silent(double now) const {
  std::vector<std::string> silent;
  for (std::size_t i = 0; i < count_; ++i) {
    if (now - last_[i].load(std::memory_order_relaxed) > silent_after_s_)
      silent.push_back(names_[i]);
  }
  return silent;
}

std::string InputWatch::Describe(double now) const {
  const std::vector<std::string> silent = Silent(now);
  if (silent.empty()) return "";
  std::ostringstream out;
  out << "silent for " << silent_after_s_ << " s: ";
  for (std::size_t i = 0; i < silent.size(); ++i) out << (i ? ", " : "") << silent[i];
  out << " (check the topic's name and message type, and ROS_IP on both machines)";
  return out.str();
}

}  // namespace keepout
