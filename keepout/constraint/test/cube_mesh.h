#pragma once

// The constraint tests' closed solid: an axis-aligned cube whose signed distance has a closed form.

#include <algorithm>
#include <cstdint>

#include <Eigen/Core>

#include "keepout/cloud/triangle_mesh.h"

namespace keepout::testing {

inline constexpr double kCubeHalf = 0.0078125;  // 2^-7 m: exact in float

// The cube of half-size kCubeHalf about the origin, wound counter-clockwise from outside.
inline TriangleMesh Cube() {
  TriangleMesh mesh;
  for (int i = 0; i < 8; ++i) {
    mesh.vertices.emplace_back(static_cast<float>(i & 1 ? kCubeHalf : -kCubeHalf),
                               static_cast<float>(i & 2 ? kCubeHalf : -kCubeHalf),
                               static_cast<float>(i & 4 ? kCubeHalf : -kCubeHalf));
  }
  const std::uint32_t quads[6][4] = {{0, 2, 3, 1}, {4, 5, 7, 6}, {0, 1, 5, 4},
                                     {2, 6, 7, 3}, {0, 4, 6, 2}, {1, 3, 7, 5}};
  for (const auto& q : quads) {
    mesh.triangles.push_back({q[0], q[1], q[2]});
    mesh.triangles.push_back({q[0], q[2], q[3]});
  }
  return mesh;
}

// The cube's signed distance in closed form.
inline double CubeDistance(const Eigen::Vector3d& p) {
  const Eigen::Vector3d q = p.cwiseAbs() - Eigen::Vector3d::Constant(kCubeHalf);
  return q.cwiseMax(0.0).norm() + std::min(q.maxCoeff(), 0.0);
}

}  // namespace keepout::testing
