#pragma once

// Poisson's input from the safety-volume code: the same normals (PCA, turned towards the camera)
// and each point's spacing, so the mesh and the point-set volume describe one surface. Shared by
// `keepout reconstruct` and `keepout demo`.

#include <vector>

#include <Eigen/Core>

#include "keepout/constraint/point_set_volume.h"

namespace keepout::apps {

struct PoissonSamples {
  std::vector<Eigen::Vector3f> points, normals;
  std::vector<float> areas_m2;  ///< empty when a spacing is unknown: the reconstruction estimates
};

/// `points` numbered as `volume` numbers its normals. A point whose neighbours gave no tangent
/// plane (isolated, or on a line of pixels) has no normal and is left out.
PoissonSamples SamplesFromVolume(const std::vector<Eigen::Vector3f>& points,
                                 const PointSetVolume& volume);

}  // namespace keepout::apps
