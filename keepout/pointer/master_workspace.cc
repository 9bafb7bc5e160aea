#include "keepout/pointer/master_workspace.h"

#include <cmath>
#include <sstream>

#include "keepout/common/error.h"

namespace keepout {

void MasterWorkspace::Validate() const {
  for (double v : {x_min_m, x_max_m, y_min_m, y_max_m}) {
    if (!std::isfinite(v)) throw InputError("master workspace: limits must be finite");
  }
  if (!(x_min_m < x_max_m) || !(y_min_m < y_max_m)) {
    std::ostringstream s;
    s << "master workspace: x [" << x_min_m << ", " << x_max_m << "] and y [" << y_min_m << ", "
      << y_max_m << "] need min < max";
    throw InputError(s.str());
  }
}

Eigen::Vector2d MasterWorkspace::Normalise(const Eigen::Vector3d& p_M) const {
  return {2.0 * (p_M.x() - x_min_m) / (x_max_m - x_min_m) - 1.0,
          2.0 * (p_M.y() - y_min_m) / (y_max_m - y_min_m) - 1.0};
}

Eigen::Vector2d NormalisedToPixel(const Eigen::Vector2d& normalised, int width, int height,
                                  bool y_up) {
  const double ny = y_up ? -normalised.y() : normalised.y();
  return {0.5 * (normalised.x() + 1.0) * (width - 1), 0.5 * (ny + 1.0) * (height - 1)};
}

}  // namespace keepout
