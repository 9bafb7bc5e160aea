#include "keepout/constraint/passivity_controller.h"

#include <algorithm>
#include <cmath>

namespace keepout {

Eigen::Vector3d PassivityController::Apply(const Eigen::Vector3d& f_C,
                                           const Eigen::Vector3d& port_C, double stored_J,
                                           double charged_J) noexcept {
  if (!params_.enabled) return f_C;
  if (!f_C.allFinite() || !port_C.allFinite() || !std::isfinite(stored_J) ||
      !std::isfinite(charged_J)) {
    Reset();
    return Eigen::Vector3d::Zero();  // nothing trustworthy to observe: no force
  }
  // What the force held over the last tick actually did: it absorbed -f·dx.
  if (have_last_) {
    last_step_C_ = port_C - last_port_C_;
    energy_J_ -= last_f_C_.dot(last_step_C_);
  }
  have_last_ = true;
  last_port_C_ = port_C;
  energy_J_ += std::max(charged_J, 0.0);
  // The reserve can never exceed what the spring stores plus the slack.
  energy_J_ = std::min(energy_J_, std::max(stored_J, 0.0) + params_.reserve_J);
  // What this tick's force will return if the port keeps moving as it did: f·dx, positive while
  // the tool leaves the wall. Lower the force so that the reserve covers it.
  const double returned = f_C.dot(last_step_C_);
  double scale = 1.0;
  if (returned > 0 && returned > energy_J_) {
    scale = std::clamp(std::max(energy_J_, 0.0) / returned, 0.0, 1.0);
    dissipated_J_ += (1.0 - scale) * returned;
  }
  last_f_C_ = scale * f_C;
  return last_f_C_;
}

}  // namespace keepout
