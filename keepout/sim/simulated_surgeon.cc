#include "keepout/sim/simulated_surgeon.h"

#include <cmath>
#include <random>
#include <string>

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
  auto positive = [](double v, const char* name) {
    if (!(v > 0) || !std::isfinite(v)) {
      throw InputError(std::string("surgeon ") + name + " = " + std::to_string(v) + " must be > 0");
    }
  };
  auto non_negative = [](double v, const char* name) {
    if (!(v >= 0) || !std::isfinite(v)) {
      throw InputError(std::string("surgeon ") + name + " = " + std::to_string(v) +
                       " must be >= 0");
    }
  };
  positive(master_mass_kg, "master_mass_kg");
  positive(hand_stiffness_N_per_m, "hand_stiffness_N_per_m");
  positive(hand_damping_ratio, "hand_damping_ratio");
  positive(motion_scale, "motion_scale");
  positive(margin_novice_m, "margin_novice_m");
  positive(margin_expert_m, "margin_expert_m");
  non_negative(press_depth_m, "press_depth_m");
  non_negative(passage_awareness, "passage_awareness");
  if (passage_awareness > 1) throw InputError("surgeon passage_awareness must be <= 1");
  non_negative(drift_novice_m, "drift_novice_m");
  non_negative(drift_expert_m, "drift_expert_m");
  positive(drift_time_s, "drift_time_s");
  non_negative(depth_drift_m, "depth_drift_m");
  non_negative(tremor_novice_m, "tremor_novice_m");
  non_negative(tremor_expert_m, "tremor_expert_m");
  positive(speed_novice_m_per_s, "speed_novice_m_per_s");
  positive(speed_expert_m_per_s, "speed_expert_m_per_s");
  non_negative(speed_variation, "speed_variation");
  if (speed_variation >= 1) throw InputError("surgeon speed_variation must be < 1");
  positive(full_speed_width_m, "full_speed_width_m");
  non_negative(reaction_novice_s, "reaction_novice_s");
  non_negative(reaction_expert_s, "reaction_expert_s");
  non_negative(pause_novice_s, "pause_novice_s");
  non_negative(pause_expert_s, "pause_expert_s");
  non_negative(warn_distance_m, "warn_distance_m");
  non_negative(haptic_reaction_s, "haptic_reaction_s");
  non_negative(avoid_step_m, "avoid_step_m");
  positive(avoid_memory_s, "avoid_memory_s");
  non_negative(force_cue_N, "force_cue_N");
  non_negative(outline_margin_novice_px, "outline_margin_novice_px");
  non_negative(outline_margin_expert_px, "outline_margin_expert_px");
  non_negative(outline_error_novice_px, "outline_error_novice_px");
  non_negative(outline_error_expert_px, "outline_error_expert_px");
}

}  // namespace keepout
