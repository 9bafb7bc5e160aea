// keepout's Poisson against the packaged reference, PCL's pcl::Poisson (the thesis's choice), on
// the same oriented points. Built only where PCL is installed (scripts/install-deps.sh bench):
// PCL stays out of the library and out of the default test build.

#include <algorithm>
#include <cmath>
#include <vector>

#include "bench/pcl_poisson.h"
#include <gtest/gtest.h>

#include "keepout/cloud/triangle_mesh.h"
#include "keepout/proximity/mesh_index.h"
#include "keepout/proximity/point_set_index.h"
#include "keepout/surface/poisson.h"

namespace keepout {
namespace {

using V = Eigen::Vector3d;

using bench::Cap;
using bench::PclPoisson;
using bench::Samples;

TEST(PoissonReferenceTest, AgreesWithPclWhereThereAreSamples) {
  const Samples s = Cap(5699);
  PoissonParams params;
  params.time_budget_s = 120;
  const TriangleMesh ours = ReconstructPoisson(s.points, s.normals, {}, params);
  const TriangleMesh reference = PclPoisson(s);
  ASSERT_GT(reference.triangles.size(), 1000u);
  const MeshIndex theirs(reference);
  const PointSetIndex samples(s.points);
  // Among the samples (within 0.5 mm of one), our vertices lie on PCL's surface (within 0.1 mm
  // for 95 %); and ours are no farther from the true sphere than PCL's own within the trim.
  std::vector<double> to_reference;
  double ours_error = 0, reference_error = 0;
  std::size_t reference_count = 0;
  for (const auto& v : ours.vertices) {
    // Beyond the last samples (the trimmed rim) each surface is its own extrapolation.
    if (samples.Nearest(v.cast<double>()).distance <= 0.5e-3) {
      to_reference.push_back(theirs.Nearest(v.cast<double>()).distance);
    }
    ours_error += std::abs((v.cast<double>() - V(0, 0, 0.11)).norm() - 0.03);
  }
  for (const auto& v : reference.vertices) {
    if (samples.Nearest(v.cast<double>()).distance > params.trim_distance_m) continue;
    reference_error += std::abs((v.cast<double>() - V(0, 0, 0.11)).norm() - 0.03);
    ++reference_count;
  }
  std::sort(to_reference.begin(), to_reference.end());
  EXPECT_LT(to_reference[to_reference.size() * 95 / 100], 0.1e-3);
  EXPECT_LE(ours_error / static_cast<double>(ours.vertices.size()),
            reference_error / static_cast<double>(reference_count));
}

}  // namespace
}  // namespace keepout
