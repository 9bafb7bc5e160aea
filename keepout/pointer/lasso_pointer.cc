#include "keepout/pointer/lasso_pointer.h"

#include <cmath>
#include <sstream>

#include "keepout/common/contract.h"
#include "keepout/common/error.h"

namespace keepout {

void PointerConfig::Validate(std::string_view where) const {
  const std::string at(where);
  workspace.Validate(at + ".workspace");
  RequireWithin(at + ": the image width", image_width, 2, 1 << 15);
  RequireWithin(at + ": the image height", image_height, 2, 1 << 15);
  RequireFinite(at + ".gripper_close_below_rad", close_below_rad);
  RequireFinite(at + ".gripper_open_above_rad", open_above_rad);
  Require(open_above_rad > close_below_rad, at + ".gripper_open_above_rad",
          "above gripper_close_below_rad (" + ShowValue(close_below_rad) + ")", open_above_rad);
  RequireAtLeast(at + ".min_vertex_spacing_px", min_vertex_spacing_px, 0);
}

LassoPointer::LassoPointer(const PointerConfig& config) : config_(config) {
  config_.Validate();
  const MasterWorkspace& w = config_.workspace;
  pixel_per_m_ = {
      (config_.x_left ? -1.0 : 1.0) * (config_.image_width - 1) / (w.x_max_m - w.x_min_m),
      (config_.y_up ? -1.0 : 1.0) * (config_.image_height - 1) / (w.y_max_m - w.y_min_m)};
}

Eigen::Vector2d LassoPointer::Clamp(const Eigen::Vector2d& pixel) const {
  return pixel.cwiseMax(Eigen::Vector2d::Zero())
      .cwiseMin(Eigen::Vector2d(config_.image_width - 1, config_.image_height - 1));
}

PointerUpdate LassoPointer::Update(const MasterSample& sample) {
  PointerUpdate update;
  auto ignore = [&](std::string reason) {
    update.event = PointerEvent::kSampleIgnored;
    update.reason = std::move(reason);
    update.pixel = pixel_;
    update.drawing = drawing_;
    return update;
  };
  if (!sample.p_M.allFinite() || !std::isfinite(sample.gripper_rad) ||
      !std::isfinite(sample.time_s)) {
    return ignore("master sample is not finite");
  }
  if (placed_ && !(sample.time_s > last_time_s_)) return ignore("master sample is out of order");

  // Move the pointer.
  if (!placed_) {
    pixel_ = Clamp(NormalisedToPixel(config_.workspace.Normalise(sample.p_M), config_.image_width,
                                     config_.image_height, config_.y_up, config_.x_left));
    placed_ = true;
  } else if (!sample.clutch) {
    const Eigen::Vector3d delta = sample.p_M - last_p_M_;
    pixel_ = Clamp(pixel_ + pixel_per_m_.cwiseProduct(delta.head<2>()));
  }
  last_p_M_ = sample.p_M;
  last_time_s_ = sample.time_s;

  // Gripper with hysteresis.
  bool pressed = false, released = false;
  if (!gripper_closed_ && sample.gripper_rad < config_.close_below_rad) {
    gripper_closed_ = pressed = true;
  } else if (gripper_closed_ && sample.gripper_rad > config_.open_above_rad) {
    gripper_closed_ = false;
    released = true;
  }

  if (pressed) {
    drawing_ = true;
    stroke_.assign(1, pixel_);
    update.event = PointerEvent::kStrokeStarted;
  } else if (drawing_) {
    if ((pixel_ - stroke_.back()).norm() >= config_.min_vertex_spacing_px)
      stroke_.push_back(pixel_);
    if (released) {
      if (pixel_ != stroke_.back()) stroke_.push_back(pixel_);
      drawing_ = false;
      if (auto problem = Lasso::Problem(stroke_, config_.min_lasso_area_px2)) {
        update.event = PointerEvent::kLassoRejected;
        update.reason = *problem;
      } else {
        update.event = PointerEvent::kLassoClosed;
        update.lasso = Lasso::FromVertices(stroke_, config_.min_lasso_area_px2);
      }
      stroke_.clear();
    }
  }
  update.pixel = pixel_;
  update.drawing = drawing_;
  return update;
}

}  // namespace keepout
