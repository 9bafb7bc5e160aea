#include "keepout/pointer/master_workspace.h"

#include <cmath>
#include <sstream>

#include "keepout/common/contract.h"
#include "keepout/common/error.h"

namespace keepout {

void MasterWorkspace::Validate(std::string_view where) const {
  const std::string at(where);
  RequireFinite(at + " x_min", x_min_m);
  RequireFinite(at + " x_max", x_max_m);
  RequireFinite(at + " y_min", y_min_m);
  RequireFinite(at + " y_max", y_max_m);
  Require(x_max_m > x_min_m, at + " x_max", "above x_min (" + ShowValue(x_min_m) + " m)", x_max_m);
  Require(y_max_m > y_min_m, at + " y_max", "above y_min (" + ShowValue(y_min_m) + " m)", y_max_m);
}

Eigen::Vector2d MasterWorkspace::Normalise(const Eigen::Vector3d& p_M) const {
  return {2.0 * (p_M.x() - x_min_m) / (x_max_m - x_min_m) - 1.0,
          2.0 * (p_M.y() - y_min_m) / (y_max_m - y_min_m) - 1.0};
}

Eigen::Vector2d NormalisedToPixel(const Eigen::Vector2d& normalised, int width, int height,
                                  bool y_up, bool x_left) {
  const double nx = x_left ? -normalised.x() : normalised.x();
  const double ny = y_up ? -normalised.y() : normalised.y();
  return {0.5 * (nx + 1.0) * (width - 1), 0.5 * (ny + 1.0) * (height - 1)};
}

}  // namespace keepout
