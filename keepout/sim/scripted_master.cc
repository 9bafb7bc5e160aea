#include "keepout/sim/scripted_master.h"

#include <cmath>
#include <numbers>
#include <random>

namespace keepout {

std::vector<MasterSample> TraceOutlineWithMaster(const std::vector<Eigen::Vector2d>& outline_px,
                                                 const PointerConfig& config,
                                                 const MasterScript& script,
                                                 ScriptSummary* summary) {
  const MasterWorkspace& w = config.workspace;
  // Metres of hand per pixel of pointer, per axis (the inverse of the pointer's gain).
  const Eigen::Vector2d m_per_px(
      (config.x_left ? -1.0 : 1.0) * (w.x_max_m - w.x_min_m) / (config.image_width - 1),
      (config.y_up ? -1.0 : 1.0) * (w.y_max_m - w.y_min_m) / (config.image_height - 1));
  // The absolute map's inverse for the first vertex.
  const Eigen::Vector2d& first = outline_px.front();
  double nx = 2.0 * first.x() / (config.image_width - 1) - 1.0;
  if (config.x_left) nx = -nx;
  double ny = 2.0 * first.y() / (config.image_height - 1) - 1.0;
  if (config.y_up) ny = -ny;
  Eigen::Vector3d hand(w.x_min_m + 0.5 * (nx + 1.0) * (w.x_max_m - w.x_min_m),
                       w.y_min_m + 0.5 * (ny + 1.0) * (w.y_max_m - w.y_min_m), 0.0);

  std::mt19937 rng(script.seed);
  std::uniform_real_distribution<double> phase(0, 2 * std::numbers::pi);
  const double phase_x = phase(rng), phase_y = phase(rng);
  const double dt = 1.0 / script.sample_rate_hz;
  std::vector<MasterSample> samples;
  double t = 0;
  auto emit = [&](double gripper, bool clutch) {
    const double a = 2 * std::numbers::pi * script.tremor_hz * t;
    MasterSample s;
    s.time_s = t;
    s.p_M = hand + script.tremor_amplitude_m *
                       Eigen::Vector3d(std::sin(a + phase_x), std::sin(1.07 * a + phase_y), 0.0);
    s.gripper_rad = gripper;
    s.clutch = clutch;
    samples.push_back(s);
    t += dt;
  };
  auto ramp = [&](double from, double to) {
    const int steps = std::max(1, static_cast<int>(script.gripper_ramp_s / dt));
    for (int i = 0; i <= steps; ++i) emit(from + (to - from) * i / steps, false);
  };

  constexpr double kOpen = 1.0, kClosed = 0.05;
  emit(kOpen, false);
  ramp(kOpen, kClosed);

  // Walk the closed outline at constant pointer speed.
  double perimeter = 0;
  const std::size_t n = outline_px.size();
  for (std::size_t i = 0; i < n; ++i) perimeter += (outline_px[(i + 1) % n] - outline_px[i]).norm();
  const double step_px = script.speed_px_per_s * dt;
  double walked = 0;
  bool repositioned = !script.reposition_halfway;
  int repositions = 0;
  for (std::size_t i = 0; i < n; ++i) {
    const Eigen::Vector2d& a = outline_px[i];
    const Eigen::Vector2d& b = outline_px[(i + 1) % n];
    const double length = (b - a).norm();
    const int steps = std::max(1, static_cast<int>(std::ceil(length / step_px)));
    for (int k = 1; k <= steps; ++k) {
      const Eigen::Vector2d delta = (b - a) / steps;
      hand.head<2>() += delta.cwiseProduct(m_per_px);
      emit(kClosed, false);
      walked += length / steps;
      if (!repositioned && walked >= 0.5 * perimeter) {
        // Clutch, bring the hand a third of the way back to the workspace centre, release.
        const Eigen::Vector3d centre(0.5 * (w.x_min_m + w.x_max_m), 0.5 * (w.y_min_m + w.y_max_m),
                                     0.0);
        const Eigen::Vector3d start = hand;
        const int clutch_steps = static_cast<int>(0.4 / dt);
        for (int c = 1; c <= clutch_steps; ++c) {
          hand = start + (centre - start) * (c / (3.0 * clutch_steps));
          emit(kClosed, true);
        }
        repositioned = true;
        ++repositions;
      }
    }
  }
  ramp(kClosed, kOpen);
  if (summary) {
    summary->samples = samples.size();
    summary->clutch_repositions = repositions;
    summary->duration_s = samples.back().time_s;
  }
  return samples;
}

}  // namespace keepout
