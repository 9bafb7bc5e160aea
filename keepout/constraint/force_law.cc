#include "keepout/constraint/force_law.h"

#include <algorithm>
#include <cmath>
#include <string>

#include "keepout/common/contract.h"

namespace keepout {

void ForceLawParams::Validate(std::string_view where) const {
  const std::string at(where);
  RequireAtLeast(at + ".kp", kp_N_per_m, 0);
  RequireAtLeast(at + ".kd", kd_Ns_per_m, 0);
  RequireAtLeast(at + ".max_force", f_max_N, 0);
  RequireAtLeast(at + ".margin_m", margin_m, 0);
  RequireAtLeast(at + ".thickness_m", thickness_m, 0);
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
                           const Eigen::Vector3d& v_tool_C, const ForceLawParams& params,
                           const Eigen::Vector3d& v_desired_C) noexcept {
  const auto zero = Eigen::Vector3d::Zero();
  if (!p_proxy_C.allFinite() || !p_tool_C.allFinite() || !v_tool_C.allFinite() ||
      !v_desired_C.allFinite())
    return zero;
  const Eigen::Vector3d push = p_proxy_C - p_tool_C;
  const double depth = push.norm();
  if (!(depth > 0)) return zero;
  const Eigen::Vector3d u = push / depth;
  const double magnitude =
      std::clamp(params.kp_N_per_m * depth + params.kd_Ns_per_m * u.dot(v_desired_C - v_tool_C),
                 0.0, params.f_max_N);
  return magnitude * u;
}

}  // namespace keepout
