#pragma once

#include <cstdint>

#include <Eigen/Core>

namespace keepout {

/// One simulated participant. Skill runs from 0 (first time at a console) to 1 (an expert); it
/// scales the motor noise, the margin kept around the tumour, the speed and the reactions below.
/// The thesis's ten volunteers were non-medical with little teleoperation experience.
struct Participant {
  int id = 1;
  double skill = 0.5;
  std::uint32_t seed = 1;
};

/// The `index`-th of a study's participants (1-based): skill drawn uniformly from
/// [0.1, 0.8] with the study's seed, and a seed of its own.
Participant MakeParticipant(int index, std::uint32_t study_seed);

/// The simulated surgeon's body and habits. Motor figures are for the tool (after the master's
/// motion scaling) unless they say master. Each noise or habit interpolates linearly between its
/// novice (skill 0) and expert (skill 1) value.
struct SurgeonModel {
  // The hand holds the master as a mass-spring-damper (master side): the hand pulls the master
  // towards where it means to be; the constraint's force pushes it back.
  double master_mass_kg = 0.4;
  double hand_stiffness_N_per_m = 150.0;
  double hand_damping_ratio = 0.7;
  double motion_scale = 0.4;  ///< tool motion per master motion (dVRK teleoperation: 0.2-0.5)

  // The intended cut: this far outside the tumour's edge (tool centre). In a passage narrower
  // than twice the margin the plan moves `passage_awareness` of the way towards its middle.
  // 0 by default, in both modalities: the plan is the same, only the feedback differs. (Thesis
  // §4.3, Fig. 4.11: without the constraint, users kept "more or less the same distance from
  // the tumour, even in the narrower passages".)
  double margin_novice_m = 0.0016, margin_expert_m = 0.0008;
  double passage_awareness = 0.0;
  double press_depth_m = 0.0006;  ///< how far below the kidney's surface the tool is held

  // Motor noise: drift (an Ornstein-Uhlenbeck process across the path and in depth) and
  // physiological tremor (three sines between 8 and 12 Hz).
  double drift_novice_m = 0.0007, drift_expert_m = 0.00025;
  double drift_time_s = 0.8;
  double depth_drift_m = 0.00015;
  double tremor_novice_m = 0.00012, tremor_expert_m = 0.00004;

  // Speed along the path, slower where the passage is narrow (the free width over 3 mm, at
  // least 0.35 of full speed), varying slowly by ±25 %.
  double speed_novice_m_per_s = 0.0014, speed_expert_m_per_s = 0.0030;
  double speed_variation = 0.25;
  double full_speed_width_m = 0.003;

  // Reactions. The surgeon notices a cue after a reaction time and steers away from the
  // artery, towards the tumour, by `avoid_step_m`; the correction fades over `avoid_memory_s`
  // (the passage is behind). While the cue lasts, each reaction time brings another step. The
  // cues: seeing the tool touch an artery (then the surgeon also stops for a moment, as after
  // a mistake); with the aids, the proximity bar turning red (the tool within
  // `warn_distance_m` of the safety volume); with the force, feeling more than `force_cue_N`
  // push on the hand, which people react to faster than to sight.
  double reaction_novice_s = 0.45, reaction_expert_s = 0.25;
  double haptic_reaction_s = 0.15;
  double pause_novice_s = 0.8, pause_expert_s = 0.3;
  double avoid_step_m = 0.00035;
  double avoid_memory_s = 3.0;
  double warn_distance_m = 0.001;
  double force_cue_N = 0.3;

  // Drawing the safety area: the outline of the arteries as the surgeon sees them, this far
  // outside their edge, traced with a smooth error of up to this many pixels.
  double outline_margin_novice_px = 9.0, outline_margin_expert_px = 5.0;
  double outline_error_novice_px = 4.0, outline_error_expert_px = 1.5;

  // Moving tissue (TissueMotion): the surgeon sees it move in the endoscope and keeps the tool
  // on the moving cut, compensating `tissue_following` of the motion (1: all of it, 0: none)
  // as it was `tissue_follow_lag_s` ago (perceiving the image and moving the hand; breathing is
  // smooth and predictable, so the lag is shorter than a reaction to a surprise).
  double tissue_following = 1.0;
  double tissue_follow_lag_s = 0.1;

  /// @throws InputError naming the bad setting.
  void Validate() const;
};

/// The hand on the master: a mass-spring-damper in the master's space. The hand pulls the master
/// towards where it means the tool to be (through the motion scale); the constraint's force acts
/// on the master; the tool follows the master, scaled: tool = origin + scale · master.
/// At rest against a wall of stiffness kp that the hand means to enter by e, the tool enters it
/// by k_hand e / (k_hand + kp · scale).
class HandOnMaster {
 public:
  HandOnMaster(const SurgeonModel& model, const Eigen::Vector3d& tool_origin_C);
  /// One semi-implicit Euler step of dt: the hand aims the tool at aim_C (moving at
  /// aim_velocity_C), and force_C pushes the master.
  void Step(const Eigen::Vector3d& aim_C, const Eigen::Vector3d& aim_velocity_C,
            const Eigen::Vector3d& force_C, double dt);
  Eigen::Vector3d tool_C() const { return origin_ + scale_ * master_; }
  const Eigen::Vector3d& master() const { return master_; }

 private:
  Eigen::Vector3d origin_;
  double scale_, mass_, stiffness_, damping_;
  Eigen::Vector3d master_{0, 0, 0}, velocity_{0, 0, 0};
};

/// a at skill 0, b at skill 1.
inline double BySkill(double novice, double expert, double skill) {
  return novice + (expert - novice) * skill;
}

}  // namespace keepout
