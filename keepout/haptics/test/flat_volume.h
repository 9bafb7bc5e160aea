#pragma once

// The haptics tests' tissue: a flat patch facing the camera (normal −z), 20 x 20 mm at 0.5 mm
// spacing, 80 mm away unless told otherwise.

#include <memory>
#include <vector>

#include <Eigen/Core>

#include "keepout/constraint/point_set_volume.h"

namespace keepout::testing {

inline std::vector<Eigen::Vector3f> FlatPatch(float z = 0.08f) {
  std::vector<Eigen::Vector3f> points;
  for (int r = -20; r <= 20; ++r) {
    for (int c = -20; c <= 20; ++c)
      points.emplace_back(0.0005f * static_cast<float>(c), 0.0005f * static_cast<float>(r), z);
  }
  return points;
}

inline PointSetVolume FlatVolume(float z = 0.08f) { return PointSetVolume(FlatPatch(z)); }

inline std::shared_ptr<const PointSetVolume> SharedFlatVolume(float z = 0.08f) {
  return std::make_shared<const PointSetVolume>(FlatPatch(z));
}

}  // namespace keepout::testing
