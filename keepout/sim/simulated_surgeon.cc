#include "keepout/sim/simulated_surgeon.h"

#include <cmath>
#include <random>
#include <string>

#include "keepout/common/contract.h"
#include "keepout/common/error.h"

namespace keepout {

Participant MakeParticipant(int index, std::uint32_t study_seed) {
  std::seed_seq seq{study_seed, static_cast<std::uint32_t>(index), 0x5eedu};
  std::mt19937 rng(seq);
  Participant p;
  p.id = index;
  p.skill = std::uniform_real_distribution<double>(0.1, 0.8)(rng);
  p.seed = static_cast<std::uint32_t>(rng());
  return p;
}

HandOnMaster::HandOnMaster(const SurgeonModel& model, const Eigen::Vector3d& tool_origin_C)
    : origin_(tool_origin_C),
      scale_(model.motion_scale),
      mass_(model.master_mass_kg),
      stiffness_(model.hand_stiffness_N_per_m),
      damping_(2 * model.hand_damping_ratio *
               std::sqrt(model.hand_stiffness_N_per_m * model.master_mass_kg)) {
  model.Validate();
}

void HandOnMaster::Step(const Eigen::Vector3d& aim_C, const Eigen::Vector3d& aim_velocity_C,
                        const Eigen::Vector3d& force_C, double dt) {
  const Eigen::Vector3d target = (aim_C - origin_) / scale_;
  const Eigen::Vector3d target_velocity = aim_velocity_C / scale_;
  const Eigen::Vector3d accel =
      (stiffness_ * (target - master_) + damping_ * (target_velocity - velocity_) + force_C) /
      mass_;
  velocity_ += accel * dt;
  master_ += velocity_ * dt;
}

void SurgeonModel::Validate() const {
  RequireAbove("surgeon.master_mass_kg", master_mass_kg, 0);
  RequireAbove("surgeon.hand_stiffness_N_per_m", hand_stiffness_N_per_m, 0);
  RequireAbove("surgeon.hand_damping_ratio", hand_damping_ratio, 0);
  RequireAbove("surgeon.motion_scale", motion_scale, 0);
  RequireAbove("surgeon.margin_novice_m", margin_novice_m, 0);
  RequireAbove("surgeon.margin_expert_m", margin_expert_m, 0);
  RequireAtLeast("surgeon.press_depth_m", press_depth_m, 0);
  RequireWithin("surgeon.passage_awareness", passage_awareness, 0.0, 1.0);
  RequireAtLeast("surgeon.drift_novice_m", drift_novice_m, 0);
  RequireAtLeast("surgeon.drift_expert_m", drift_expert_m, 0);
  RequireAbove("surgeon.drift_time_s", drift_time_s, 0);
  RequireAtLeast("surgeon.depth_drift_m", depth_drift_m, 0);
  RequireAtLeast("surgeon.tremor_novice_m", tremor_novice_m, 0);
  RequireAtLeast("surgeon.tremor_expert_m", tremor_expert_m, 0);
  RequireAbove("surgeon.speed_novice_m_per_s", speed_novice_m_per_s, 0);
  RequireAbove("surgeon.speed_expert_m_per_s", speed_expert_m_per_s, 0);
  Require(speed_variation >= 0 && speed_variation < 1, "surgeon.speed_variation", "in [0, 1)",
          speed_variation);
  RequireAbove("surgeon.full_speed_width_m", full_speed_width_m, 0);
  RequireAtLeast("surgeon.reaction_novice_s", reaction_novice_s, 0);
  RequireAtLeast("surgeon.reaction_expert_s", reaction_expert_s, 0);
  RequireAtLeast("surgeon.pause_novice_s", pause_novice_s, 0);
  RequireAtLeast("surgeon.pause_expert_s", pause_expert_s, 0);
  RequireAtLeast("surgeon.warn_distance_m", warn_distance_m, 0);
  RequireAtLeast("surgeon.haptic_reaction_s", haptic_reaction_s, 0);
  RequireWithin("surgeon.tissue_following", tissue_following, 0.0, 1.0);
  RequireWithin("surgeon.tissue_follow_lag_s", tissue_follow_lag_s, 0.0, 2.0);
  RequireAtLeast("surgeon.avoid_step_m", avoid_step_m, 0);
  RequireAbove("surgeon.avoid_memory_s", avoid_memory_s, 0);
  RequireAtLeast("surgeon.force_cue_N", force_cue_N, 0);
  RequireAtLeast("surgeon.outline_margin_novice_px", outline_margin_novice_px, 0);
  RequireAtLeast("surgeon.outline_margin_expert_px", outline_margin_expert_px, 0);
  RequireAtLeast("surgeon.outline_error_novice_px", outline_error_novice_px, 0);
  RequireAtLeast("surgeon.outline_error_expert_px", outline_error_expert_px, 0);
}

}  // namespace keepout
