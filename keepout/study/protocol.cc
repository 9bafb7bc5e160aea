#include "keepout/study/protocol.h"

#include <random>
#include <utility>

namespace keepout {

std::vector<PlannedTrial> ProtocolPlan(unsigned seed) {
  std::vector<PlannedTrial> test;
  for (const Modality m : {Modality::kConstrained, Modality::kUnconstrained}) {
    for (int r = 1; r <= 3; ++r) test.push_back({.modality = m, .repetition = r});
  }
  std::mt19937 rng(seed);
  for (std::size_t i = test.size() - 1; i > 0; --i) {
    std::swap(test[i], test[rng() % (i + 1)]);
  }
  int seen[2] = {0, 0};
  std::vector<PlannedTrial> plan{{.modality = Modality::kConstrained, .training = true}};
  for (std::size_t i = 0; i < test.size(); ++i) {
    PlannedTrial t = test[i];
    t.repetition = ++seen[t.modality == Modality::kConstrained ? 1 : 0];
    t.order = static_cast<int>(i) + 1;
    plan.push_back(t);
  }
  return plan;
}

}  // namespace keepout
