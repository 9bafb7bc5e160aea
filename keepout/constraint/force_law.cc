#include "keepout/constraint/force_law.h"

#include <algorithm>
#include <cmath>
#include <string>

#include "keepout/common/error.h"

namespace keepout {

void ForceLawParams::Validate() const {
  const std::pair<const char*, double> values[] = {{"kp", kp_N_per_m},
                                                   {"kd", kd_Ns_per_m},
                                                   {"f_max", f_max_N},
                                                   {"margin", margin_m},
                                                   {"thickness", thickness_m}};
  for (const auto& [name, value] : values) {
    if (!std::isfinite(value) || value < 0) {
      throw InputError(std::string("force law: ") + name + " = " + std::to_string(value) +
                       " must be finite and >= 0");
    }
  }
}

bool InsideVolume(const SurfaceQuery& query, const ForceLawParams& params) noexcept {
  return query.d_m >= -params.thickness_m && query.d_m < params.margin_m;
}

Eigen::Vector3d WallForce(const SurfaceQuery& query, const Eigen::Vector3d& v_tool_C,
                          const ForceLawParams& params) noexcept {
  const auto zero = Eigen::Vector3d::Zero();
  if (!std::isfinite(query.d_m) || !query.n_C.allFinite() || !v_tool_C.allFinite()) return zero;
  // A normal that is not unit length is a fault upstream: no force rather than a scaled one.
  const double n_norm = query.n_C.norm();
  if (!(std::abs(n_norm - 1.0) < 1e-3)) return zero;
  if (!InsideVolume(query, params)) return zero;
  const Eigen::Vector3d n = query.n_C / n_norm;
  const double normal =
      params.kp_N_per_m * (params.margin_m - query.d_m) - params.kd_Ns_per_m * n.dot(v_tool_C);
  // NaN cannot reach here, but an overflowing product (1e30 velocities) gives +-inf: clamp.
  const double magnitude = std::clamp(normal, 0.0, params.f_max_N);
  return magnitude * n;
}

Eigen::Vector3d ProxyForce(const Eigen::Vector3d& p_proxy_C, const Eigen::Vector3d& p_tool_C,
                           const Eigen::Vector3d& v_tool_C, const ForceLawParams& params) noexcept {
  const auto zero = Eigen::Vector3d::Zero();
  if (!p_proxy_C.allFinite() || !p_tool_C.allFinite() || !v_tool_C.allFinite()) return zero;
  const Eigen::Vector3d push = p_proxy_C - p_tool_C;
  const double depth = push.norm();
  if (!(depth > 0)) return zero;
  const Eigen::Vector3d u = push / depth;
  const double magnitude = std::clamp(
      params.kp_N_per_m * depth - params.kd_Ns_per_m * u.dot(v_tool_C), 0.0, params.f_max_N);
  return magnitude * u;
}

}  // namespace keepout
