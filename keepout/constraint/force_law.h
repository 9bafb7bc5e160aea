#pragma once

#include <cstdint>
#include <string_view>

#include <Eigen/Core>

namespace keepout {

/// The visco-elastic wall of thesis eq. 3.2, with the defaults of §4.1.
struct ForceLawParams {
  double kp_N_per_m = 1000.0;  ///< stiffness
  double kd_Ns_per_m = 10.0;   ///< damping
  double f_max_N = 4.0;        ///< the force never exceeds this
  double margin_m = 0.0;       ///< the wall stands this far in front of the surface
  /// The keep-out solid reaches this far behind the surface (DESIGN §2; an open patch's force
  /// acts down to this far behind it).
  double thickness_m = 0.020;

  /// @throws InputError naming the first parameter that is negative or not finite.
  /// @param where how the settings are named where they came from (the node config names them
  ///        haptics.kp, haptics.kd, haptics.max_force, haptics.margin_m, haptics.thickness_m).
  /// @throws InputError "WHERE.kp must be finite and >= 0, got -1".
  void Validate(std::string_view where = "haptics") const;
};

/// Where the tool is relative to the safety surface: c is the closest surface point, n the unit
/// normal there (pointing out of the tissue, towards the camera), d = n·(x − c) the signed
/// distance of tool tip x (positive in front of the surface).
struct SurfaceQuery {
  static constexpr std::uint32_t kNoFeature = 0xFFFFFFFFu;
  Eigen::Vector3d c_C{0, 0, 0};
  Eigen::Vector3d n_C{0, 0, 1};
  double d_m = 0;
  /// Which element of the volume c lies on (a mesh volume's triangle), to pass back to
  /// SafetyVolume::QueryNear for a nearby point; kNoFeature where the volume has none.
  std::uint32_t feature = kNoFeature;
};

/// True where the force acts: −thickness ≤ d < margin.
bool InsideVolume(const SurfaceQuery& query, const ForceLawParams& params) noexcept;

/// Thesis eq. 3.2 along the normal: f = kp (p_d − p_c) + kd (ṗ_d − ṗ_c) with the desired point
/// p_d = c + margin·n and ṗ_d = 0, i.e. the normal force kp (margin − d) − kd (n·v). It is
/// unilateral (never pulls the tool in: a negative normal force becomes 0), exactly zero outside
/// the volume, and clamped to ‖f‖ ≤ f_max. Non-finite inputs, and a normal whose length is off
/// 1 by more than 1e-3, give zero force.
Eigen::Vector3d WallForce(const SurfaceQuery& query, const Eigen::Vector3d& v_tool_C,
                          const ForceLawParams& params) noexcept;

/// Thesis eq. 3.2 on a proxy (DESIGN §2): f = kp (p_d − p_c) + kd (ṗ_d − ṗ_c) with p_d the
/// proxy, ṗ_d the velocity of the surface there (`v_desired_C`: 0 for still tissue, the
/// tissue's own where an area follows it), and the damping taken along the push direction
/// u = (p_d − p_c)/|p_d − p_c| only: f = clamp(kp |p_d − p_c| + kd u·(ṗ_d − v), 0, f_max) u. A
/// tool that moves with the tissue is not damped; tissue that moves into a still tool pushes
/// harder. The
/// tangential part of the thesis's damping is left out on purpose: it is a viscous drag on a
/// tool sliding along the wall (0.5 N at 50 mm/s for kd = 10 N s/m, measured in
/// haptic_controller_test) that resists the surgeon's motion along the area without keeping the
/// tool out. Unilateral (never pulls in), exactly zero when the proxy is the tool point, and zero
/// for non-finite input.
Eigen::Vector3d ProxyForce(const Eigen::Vector3d& p_proxy_C, const Eigen::Vector3d& p_tool_C,
                           const Eigen::Vector3d& v_tool_C, const ForceLawParams& params,
                           const Eigen::Vector3d& v_desired_C = Eigen::Vector3d::Zero()) noexcept;

}  // namespace keepout
