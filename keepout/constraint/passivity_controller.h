#pragma once

#include <Eigen/Core>

namespace keepout {

struct PassivityParams {
  bool enabled = true;
  /// Energy the observer may hold in reserve beyond what the virtual spring stores, joules. The
  /// reserve is what earlier dissipation lets the wall give back later; capping it keeps a long
  /// contact from banking energy that a later oscillation could spend.
  double reserve_J = 1e-4;
};

/// Time-domain passivity observer and controller (Hannaford & Ryu 2002) for the unilateral wall.
///
/// The observer sums the energy the environment has absorbed at the master's port,
/// W = −Σ f·Δx (positive: the wall took energy from the hand). A passive wall keeps W ≥ 0.
/// Sampling, a slow pose stream and delay make the plain law return more energy on the way out
/// than it took on the way in; where a tick's force would drive W below zero, the controller
/// lowers the force (a variable damper along the normal, acting only while the tool leaves the
/// wall) just enough to keep W ≥ 0. It never raises the force, never reverses it and never
/// turns it sideways, so the wall stays unilateral and within f_max.
///
/// A ramp that raises the force with the tool already inside charges the spring without motion;
/// the caller reports that energy, so a wall that appears around the tool can still push it out.
/// The reserve is bounded by the energy the virtual spring legitimately stores,
/// ½·kp·(margin − d)², plus `reserve_J`: outside the wall it drains to that slack, so every
/// contact starts afresh. Real-time safe: no allocation, no exceptions.
class PassivityController {
 public:
  explicit PassivityController(const PassivityParams& params = {}) noexcept : params_(params) {}

  /// Forgets the observed energy (a new volume, a re-armed stream).
  void Reset() noexcept {
    energy_J_ = 0;
    have_last_ = false;
    last_f_C_.setZero();
    last_step_C_.setZero();
  }

  /// @param f_C the wall force this tick.
  /// @param port_C the position of the master's port this tick, in the same frame and in the
  ///        tool's units (metres of tool motion: a teleoperated master's position times the
  ///        motion scale), because the energy is bounded by what the spring stores. The energy is summed from its
  ///        displacements, so the observer is exact for a force held over each tick.
  /// @param stored_J what the virtual spring stores now, ½·kp·penetration² (times the ramp).
  /// @param charged_J energy put into the spring this tick without motion, by a force that
  ///        ramps in with the tool already inside: the spring may give that back.
  /// @return the force to apply: f_C scaled by a factor in [0, 1].
  Eigen::Vector3d Apply(const Eigen::Vector3d& f_C, const Eigen::Vector3d& port_C, double stored_J,
                        double charged_J = 0) noexcept;

  /// The observed energy absorbed by the wall so far (after the controller acted), joules.
  double energy_J() const noexcept { return energy_J_; }
  /// The energy the controller has dissipated so far, joules.
  double dissipated_J() const noexcept { return dissipated_J_; }

 private:
  PassivityParams params_;
  double energy_J_ = 0;
  double dissipated_J_ = 0;
  bool have_last_ = false;
  Eigen::Vector3d last_port_C_{0, 0, 0};
  Eigen::Vector3d last_f_C_{0, 0, 0};
  Eigen::Vector3d last_step_C_{0, 0, 0};
};

}  // namespace keepout
