#pragma once

#include <cstdint>
#include <vector>

#include <Eigen/Core>

#include "keepout/pointer/lasso_pointer.h"

namespace keepout {

/// How the simulated surgeon's hand moves while drawing.
struct MasterScript {
  double sample_rate_hz = 100.0;       ///< the dVRK publishes master poses at 100 Hz by default
  double speed_px_per_s = 250.0;       ///< pointer speed along the outline
  double tremor_amplitude_m = 0.0001;  ///< physiological tremor, about 0.1 mm at 8–12 Hz
  double tremor_hz = 10.0;
  bool reposition_halfway = true;  ///< clutch and move the hand back halfway, as surgeons do
  double gripper_ramp_s = 0.15;    ///< time to close or open the gripper
  std::uint32_t seed = 1;
};

/// What a script did, for reports.
struct ScriptSummary {
  std::size_t samples = 0;
  int clutch_repositions = 0;
  double duration_s = 0;
};

/// Master samples that draw `outline_px` (a closed outline in pixels) through a LassoPointer with
/// `config`: the hand starts where the workspace map puts the first outline vertex, closes the
/// gripper, traces the outline with tremor, clutches halfway to bring the hand back towards the
/// workspace centre (the pointer must not move meanwhile), finishes the loop and opens the
/// gripper.
std::vector<MasterSample> TraceOutlineWithMaster(const std::vector<Eigen::Vector2d>& outline_px,
                                                 const PointerConfig& config,
                                                 const MasterScript& script = {},
                                                 ScriptSummary* summary = nullptr);

}  // namespace keepout
