#pragma once

#include <Eigen/Core>

#include "keepout/sim/nephrectomy_scene.h"

namespace keepout {

/// How the anatomy moves under a still endoscope (issue 20, point 1). Off by default: the scene
/// holds still, as in the thesis.
///
/// Breathing moves the kidney, the tumour and the arteries together, rigidly, along the task
/// plane's v axis (image up in the built-in scene: the kidney's cranio-caudal excursion). Its
/// waveform is Lujan's respiratory model (Lujan et al., Med. Phys. 26(5), 1999):
/// s(t) = sin^(2n)(π f t), which rests near end-exhale (s = 0) for most of the cycle and peaks
/// briefly at inhale (s = 1). `breathing_amplitude_m` is the peak-to-peak excursion.
///
/// The bulge is a smooth non-rigid deformation with the same phase: the tissue around the task
/// site rises towards the camera by `bulge_m` · s(t) · exp(−|q − site|² / (2 σ²)), σ =
/// `bulge_radius_m`, as an organ swells and subsides under a pulsing vessel or an insufflated
/// neighbour. It is kept gentle enough that the motion has an exact inverse (Validate).
struct TissueMotion {
  double breathing_amplitude_m = 0;  ///< peak to peak, along the site's v axis
  double breathing_hz = 0.25;        ///< 15 breaths a minute
  int lujan_power = 2;               ///< n: the higher, the shorter the inhale peak
  double bulge_m = 0;                ///< peak rise at the site, along its normal
  double bulge_radius_m = 0.015;     ///< σ of the bulge
  double camera_hz = 30;             ///< how often the endoscope sees the moving scene

  bool moving() const { return breathing_amplitude_m > 0 || bulge_m > 0; }
  /// The bulge's steepest slope |∇u|, at |q − site| = σ: bulge / σ · e^(−1/2).
  double BulgeSlope() const;
  /// @throws InputError naming the bad setting (negative, not finite, a frequency out of
  /// [0.01, 5] Hz, or a bulge so steep that |∇u| ≥ 0.5 and the motion could fold the tissue).
  void Validate() const;
};

/// A TissueMotion bound to a scene. The scene's own coordinates are the tissue's rest frame:
/// a point q of the tissue is at ToCamera(q, t) in C at time t, and at q itself at t = 0 (the
/// motion starts at rest, at end-exhale).
class MovingAnatomy {
 public:
  /// @throws InputError for an invalid motion.
  MovingAnatomy(const TissueMotion& motion, const NephrectomyScene& rest);

  bool moving() const { return motion_.moving(); }
  const TissueMotion& motion() const { return motion_; }
  /// s(t) in [0, 1], and its time derivative.
  double Phase(double t) const;
  double PhaseRate(double t) const;
  /// Where tissue point q (rest frame) is at time t, in C.
  Eigen::Vector3d ToCamera(const Eigen::Vector3d& q, double t) const;
  /// The tissue point at p_C at time t: the exact inverse of ToCamera (a fixed-point iteration
  /// that contracts by |∇u| < 0.5 a step, run to 1e-12 m).
  Eigen::Vector3d ToRest(const Eigen::Vector3d& p_C, double t) const;
  /// ToCamera and ToRest at a phase s = Phase(t) computed once (for many points at one time).
  Eigen::Vector3d ToCameraAtPhase(const Eigen::Vector3d& q, double s) const;
  Eigen::Vector3d ToRestAtPhase(const Eigen::Vector3d& p_C, double s) const;
  /// The velocity in C of tissue point q at time t.
  Eigen::Vector3d Velocity(const Eigen::Vector3d& q, double t) const;
  /// The bound on |∇u| (the bulge's steepest slope at its peak): distances measured in the rest
  /// frame are within a factor [1 − L, 1 + L] of the moving tissue's.
  double Lipschitz() const { return motion_.BulgeSlope(); }
  /// `rest` (the scene this was made with) as it is at time t: every mesh vertex moved; the task
  /// frame stays at rest.
  NephrectomyScene SceneAt(const NephrectomyScene& rest, double t) const;

 private:
  /// exp(−|q − site|² / 2σ²): the bulge's profile at q.
  double Bump(const Eigen::Vector3d& q) const;

  TissueMotion motion_;
  Eigen::Vector3d site_, normal_, axis_;
};

}  // namespace keepout
