#include "apps/poisson_samples.h"

#include <cmath>

namespace keepout::apps {

PoissonSamples SamplesFromVolume(const std::vector<Eigen::Vector3f>& points,
                                 const PointSetVolume& volume) {
  PoissonSamples samples;
  bool spacing_known = true;
  for (std::size_t k = 0; k < points.size(); ++k) {
    const Eigen::Vector3d& normal = volume.normal(k);
    if (!normal.allFinite()) continue;
    samples.points.push_back(points[k]);
    samples.normals.push_back(normal.cast<float>());
    const double spacing = volume.spacing(k);
    spacing_known = spacing_known && std::isfinite(spacing) && spacing > 0;
    samples.areas_m2.push_back(static_cast<float>(spacing * spacing));
  }
  if (!spacing_known) samples.areas_m2.clear();
  return samples;
}

}  // namespace keepout::apps
