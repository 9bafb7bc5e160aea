#pragma once

#include <vector>

#include "keepout/common/modality.h"

namespace keepout {

/// One trial of a participant's plan.
struct PlannedTrial {
  Modality modality = Modality::kConstrained;
  int repetition = 1;  ///< within its modality
  int order = 0;       ///< its place in the protocol's test (1-based), 0 outside a protocol
  bool training = false;
};

/// The thesis's protocol for one participant (§4.2): a free training trial, then 3 constrained
/// and 3 unconstrained in an order that is a function of the seed alone (a Fisher-Yates shuffle on
/// std::mt19937's outputs, the same on every machine). Each modality's repetitions are numbered
/// in the order they come. `keepout interactive --protocol` runs it at a desk; `keepout protocol`
/// prints it as keepout_node task-mode launches for a dVRK console.
std::vector<PlannedTrial> ProtocolPlan(unsigned seed);

}  // namespace keepout
