#include "keepout/sim/tissue_motion.h"

#include <cmath>
#include <iomanip>
#include <sstream>

#include "keepout/common/contract.h"
#include "keepout/common/error.h"

namespace keepout {
namespace {

constexpr double kPi = 3.14159265358979323846;

}  // namespace

double TissueMotion::BulgeSlope() const { return bulge_m / bulge_radius_m * std::exp(-0.5); }

void TissueMotion::Validate() const {
  RequireAtLeast("motion.breathing_amplitude_m", breathing_amplitude_m, 0);
  RequireWithin("motion.breathing_hz", breathing_hz, 0.01, 5.0);
  RequireWithin("motion.lujan_power", lujan_power, 1, 6);
  RequireAtLeast("motion.bulge_m", bulge_m, 0);
  RequireAbove("motion.bulge_radius_m", bulge_radius_m, 0);
  RequireWithin("motion.camera_hz", camera_hz, 1.0, 1000.0);
  const double slope = BulgeSlope();
  if (!(slope < 0.5)) {
    std::ostringstream message;
    message << std::setprecision(3) << "motion.bulge_m: a bulge of " << bulge_m * 1000
            << " mm over a radius of " << bulge_radius_m * 1000 << " mm is too steep (slope "
            << slope << ", must be < 0.5): make it lower or wider";
    throw InputError(message.str());
  }
}

MovingAnatomy::MovingAnatomy(const TissueMotion& motion, const NephrectomyScene& rest)
    : motion_(motion),
      site_(rest.site_C),
      normal_(rest.normal_C.normalized()),
      axis_(rest.v_C.normalized()) {
  motion_.Validate();
}

double MovingAnatomy::Bump(const Eigen::Vector3d& q) const {
  const double sigma = motion_.bulge_radius_m;
  return std::exp(-0.5 * (q - site_).squaredNorm() / (sigma * sigma));
}

double MovingAnatomy::Phase(double t) const {
  if (!moving()) return 0;
  const double s = std::sin(kPi * motion_.breathing_hz * t);
  return std::pow(s * s, motion_.lujan_power);
}

double MovingAnatomy::PhaseRate(double t) const {
  if (!moving()) return 0;
  const double a = kPi * motion_.breathing_hz * t;
  const int n = motion_.lujan_power;
  return 2 * n * std::pow(std::sin(a), 2 * n - 1) * std::cos(a) * kPi * motion_.breathing_hz;
}

Eigen::Vector3d MovingAnatomy::ToCamera(const Eigen::Vector3d& q, double t) const {
  return ToCameraAtPhase(q, Phase(t));
}

Eigen::Vector3d MovingAnatomy::ToCameraAtPhase(const Eigen::Vector3d& q, double s) const {
  if (!moving()) return q;
  return q + s * (motion_.breathing_amplitude_m * axis_ + motion_.bulge_m * Bump(q) * normal_);
}

Eigen::Vector3d MovingAnatomy::ToRest(const Eigen::Vector3d& p_C, double t) const {
  return ToRestAtPhase(p_C, Phase(t));
}

Eigen::Vector3d MovingAnatomy::ToRestAtPhase(const Eigen::Vector3d& p_C, double s) const {
  if (!moving()) return p_C;
  const Eigen::Vector3d r = p_C - s * motion_.breathing_amplitude_m * axis_;
  if (motion_.bulge_m == 0 || s == 0) return r;
  const double lift = s * motion_.bulge_m;
  Eigen::Vector3d q = r;
  for (int k = 0; k < 100; ++k) {  // contracts by the slope (< 0.5) a step: ~40 steps at most
    const Eigen::Vector3d next = r - lift * Bump(q) * normal_;
    const double step = (next - q).norm();
    q = next;
    if (step < 1e-12) break;
  }
  return q;
}

Eigen::Vector3d MovingAnatomy::Velocity(const Eigen::Vector3d& q, double t) const {
  if (!moving()) return Eigen::Vector3d::Zero();
  return PhaseRate(t) *
         (motion_.breathing_amplitude_m * axis_ + motion_.bulge_m * Bump(q) * normal_);
}

NephrectomyScene MovingAnatomy::SceneAt(const NephrectomyScene& rest, double t) const {
  NephrectomyScene moved = rest;
  if (!moving()) return moved;
  const double s = Phase(t);
  auto move = [&](TriangleMesh* mesh) {
    for (auto& v : mesh->vertices) v = ToCameraAtPhase(v.cast<double>(), s).cast<float>();
  };
  move(&moved.kidney);
  move(&moved.tumour);
  for (TriangleMesh& artery : moved.arteries) move(&artery);
  return moved;
}

}  // namespace keepout
