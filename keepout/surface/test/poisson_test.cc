#include "keepout/surface/poisson.h"

#include <algorithm>
#include <cmath>
#include <map>
#include <numbers>
#include <random>
#include <utility>
#include <vector>

#include <Eigen/Geometry>
#include <gtest/gtest.h>

#include "keepout/common/error.h"
#include "keepout/fixtures/surface_samples.h"

namespace keepout {
namespace {

using V = Eigen::Vector3d;

using Samples = testing::SurfaceSamples;
using testing::SphereSamples;

// Edge use: each undirected edge with the number of faces on it, and whether every directed
// edge appears at most once (consistent winding).
struct EdgeCount {
  std::size_t edges = 0, boundary = 0, non_manifold = 0;
  bool consistent = true;
};
EdgeCount CountEdges(const TriangleMesh& mesh) {
  std::map<std::pair<std::uint32_t, std::uint32_t>, int> directed;
  for (const auto& t : mesh.triangles) {
    for (int e = 0; e < 3; ++e) ++directed[{t[e], t[(e + 1) % 3]}];
  }
  EdgeCount count;
  for (const auto& [edge, uses] : directed) {
    if (uses > 1) count.consistent = false;
    const auto reverse = directed.find({edge.second, edge.first});
    const int total = uses + (reverse == directed.end() ? 0 : reverse->second);
    if (edge.first < edge.second || reverse == directed.end()) ++count.edges;
    if (total == 1) ++count.boundary;
    if (total > 2) ++count.non_manifold;
  }
  return count;
}

double Percentile(std::vector<double> values, double p) {
  std::sort(values.begin(), values.end());
  return values[static_cast<std::size_t>(p * static_cast<double>(values.size() - 1))];
}

// Tests check results, not speed: a budget that a sanitizer build's 10x slowdown cannot trip.
PoissonParams Unhurried() {
  PoissonParams params;
  params.time_budget_s = 120;
  return params;
}

PoissonParams Closed() {
  PoissonParams params = Unhurried();
  params.trim_distance_m = 0;
  return params;
}

TEST(PoissonTest, ASphereReconstructsWatertightAndRound) {
  const V centre(0.01, -0.005, 0.1);
  const double radius = 0.02;
  const Samples s = SphereSamples(4000, centre, radius);
  PoissonStats stats;
  const TriangleMesh mesh = ReconstructPoisson(s.points, s.normals, {}, Closed(), &stats);
  ASSERT_GT(mesh.triangles.size(), 1000u);
  const EdgeCount edges = CountEdges(mesh);
  EXPECT_EQ(edges.boundary, 0u);
  EXPECT_EQ(edges.non_manifold, 0u);
  EXPECT_TRUE(edges.consistent);
  // Euler characteristic of a sphere.
  EXPECT_EQ(static_cast<long>(mesh.vertices.size()) - static_cast<long>(edges.edges) +
                static_cast<long>(mesh.triangles.size()),
            2);
  // Faces point out, and the enclosed volume is the ball's.
  EXPECT_NEAR(mesh.SignedVolume() / (4.0 / 3.0 * M_PI * radius * radius * radius), 1.0, 0.01);
  std::vector<double> error;
  for (const auto& v : mesh.vertices)
    error.push_back(std::abs((v.cast<double>() - centre).norm() - radius));
  EXPECT_LT(Percentile(error, 0.5), 0.05e-3);
  EXPECT_LT(Percentile(error, 1.0), 0.2e-3);
  EXPECT_LE(stats.relative_residual, PoissonParams{}.tolerance);
  EXPECT_LT(stats.iterations, 30);  // the multigrid preconditioner does its job
}

TEST(PoissonTest, AnOpenPatchStaysOpenAndNearItsPoints) {
  // A view of a sphere cap (radius 30 mm, centre 110 mm from the camera), normals to the camera.
  const V centre(0, 0, 0.11);
  const Samples s = SphereSamples(5699, centre, 0.03, 0.6);
  const PoissonParams params = Unhurried();  // trimmed at 2 mm
  const TriangleMesh mesh = ReconstructPoisson(s.points, s.normals, {}, params);
  ASSERT_GT(mesh.triangles.size(), 1000u);
  const EdgeCount edges = CountEdges(mesh);
  EXPECT_GT(edges.boundary, 50u);  // open: a rim
  EXPECT_EQ(edges.non_manifold, 0u);
  EXPECT_TRUE(edges.consistent);
  // Brute force: no vertex farther than the trim distance from an input point.
  double farthest = 0;
  for (const auto& v : mesh.vertices) {
    double nearest = INFINITY;
    for (const auto& p : s.points) nearest = std::min(nearest, (v - p).cast<double>().norm());
    farthest = std::max(farthest, nearest);
  }
  EXPECT_LE(farthest, params.trim_distance_m + 1e-9);
  // Every face, and the vertex normals, face the camera.
  for (const auto& t : mesh.triangles) {
    const V a = mesh.vertices[t[0]].cast<double>(), b = mesh.vertices[t[1]].cast<double>(),
            c = mesh.vertices[t[2]].cast<double>();
    ASSERT_GT((b - a).cross(c - a).dot(-(a + b + c) / 3), 0.0);
  }
  for (const auto& n : mesh.normals) ASSERT_LT(n.z(), 0.0f);
}

// The distance from the reconstruction to the true surface: its median and 95th percentile over
// the vertices, for a cap and a wavy sheet, with and without the refinement onto the points.
struct Quality {
  double p50, p95;
};
Quality CapQuality(bool refine) {
  const V centre(0, 0, 0.11);
  const Samples cap = SphereSamples(5699, centre, 0.03, 0.6);
  PoissonParams params = Unhurried();
  params.refine = refine;
  std::vector<double> error;
  for (const auto& v : ReconstructPoisson(cap.points, cap.normals, {}, params).vertices) {
    error.push_back(std::abs((v.cast<double>() - centre).norm() - 0.03));
  }
  return {Percentile(error, 0.5), Percentile(error, 0.95)};
}
Quality SheetQuality(bool refine) {
  Samples sheet;
  const double z0 = 0.09, amplitude = 0.002, length = 0.004;
  auto height = [&](double x, double y) {
    return z0 + amplitude * std::sin(x / length) * std::cos(y / length);
  };
  for (int r = 0; r < 80; ++r) {
    for (int c = 0; c < 80; ++c) {
      const double x = -0.015 + 0.03 * c / 79.0, y = -0.015 + 0.03 * r / 79.0;
      const double gx = amplitude / length * std::cos(x / length) * std::cos(y / length),
                   gy = -amplitude / length * std::sin(x / length) * std::sin(y / length);
      sheet.points.push_back(V(x, y, height(x, y)).cast<float>());
      sheet.normals.push_back(V(gx, gy, -1).normalized().cast<float>());
    }
  }
  PoissonParams params = Unhurried();
  params.refine = refine;
  std::vector<double> error;
  for (const auto& v : ReconstructPoisson(sheet.points, sheet.normals, {}, params).vertices) {
    // The vertical gap bounds the distance to the sheet from above.
    error.push_back(std::abs(v.z() - height(v.x(), v.y())));
  }
  return {Percentile(error, 0.5), Percentile(error, 0.95)};
}

TEST(PoissonTest, TheDistanceToTheTruthIsSmallOnAnalyticSurfaces) {
  // The indicator alone places the surface to a fraction of the 0.58 mm cell; the refinement
  // onto the samples' tangent planes to a few micrometres inside the patch (the 95th percentile
  // is the 2 mm rim beyond the last samples, where the truth is an extrapolation).
  const Quality cap = CapQuality(false), cap_refined = CapQuality(true);
  const Quality sheet = SheetQuality(false), sheet_refined = SheetQuality(true);
  EXPECT_LT(cap.p50, 0.03e-3);
  EXPECT_LT(cap.p95, 0.25e-3);
  EXPECT_LT(cap_refined.p50, 0.005e-3);
  EXPECT_LT(cap_refined.p95, 0.08e-3);
  EXPECT_LT(sheet.p50, 0.05e-3);
  EXPECT_LT(sheet.p95, 0.25e-3);
  EXPECT_LT(sheet_refined.p50, 0.01e-3);
  EXPECT_LT(sheet_refined.p95, 0.1e-3);
}

TEST(PoissonTest, AFlatPatchWithItsNormalsIsFine) {
  Samples s;
  for (int r = 0; r < 30; ++r) {
    for (int c = 0; c < 30; ++c) {
      s.points.emplace_back(0.001f * static_cast<float>(c), 0.001f * static_cast<float>(r), 0.08f);
      s.normals.emplace_back(0, 0, -1);
    }
  }
  const TriangleMesh mesh = ReconstructPoisson(s.points, s.normals, {}, Unhurried());
  ASSERT_GT(mesh.triangles.size(), 100u);
  for (const auto& v : mesh.vertices) EXPECT_NEAR(v.z(), 0.08, 0.05e-3);
}

TEST(PoissonTest, RepeatedPointsAreHarmless) {
  // Every sample ten times (its 8 nearest neighbours are its copies), a tenth of them 53 times:
  // the same sphere.
  const V centre(0, 0, 0.1);
  const Samples once = SphereSamples(3000, centre, 0.02);
  Samples repeated;
  for (std::size_t i = 0; i < once.points.size(); ++i) {
    const int copies = i % 10 == 0 ? 53 : 10;  // no point has a neighbour of its own
    for (int c = 0; c < copies; ++c) {
      repeated.points.push_back(once.points[i]);
      repeated.normals.push_back(once.normals[i]);
    }
  }
  const TriangleMesh mesh = ReconstructPoisson(repeated.points, repeated.normals, {}, Closed());
  ASSERT_GT(mesh.triangles.size(), 1000u);
  EXPECT_EQ(CountEdges(mesh).boundary, 0u);
  for (const auto& v : mesh.vertices) {
    ASSERT_NEAR((v.cast<double>() - centre).norm(), 0.02, 0.2e-3);
  }
}

TEST(PoissonTest, BadInputIsRejectedByName) {
  const Samples sphere = SphereSamples(200, V(0, 0, 0.1), 0.01);
  auto expect_error = [](const Samples& s, const std::string& words,
                         const PoissonParams& params = {}) {
    try {
      ReconstructPoisson(s.points, s.normals, {}, params);
      ADD_FAILURE() << "no error; expected one about " << words;
    } catch (const InputError& e) {
      EXPECT_NE(std::string(e.what()).find(words), std::string::npos) << e.what();
    }
  };
  Samples few = sphere;
  few.points.resize(19);
  few.normals.resize(19);
  expect_error(few, "at least 20");
  Samples nan_normal = sphere;
  nan_normal.normals[7] = Eigen::Vector3f::Constant(NAN);
  expect_error(nan_normal, "point 7 has a NaN normal");
  Samples zero_normal = sphere;
  zero_normal.normals[9].setZero();
  expect_error(zero_normal, "point 9 has a zero normal");
  Samples nan_point = sphere;
  nan_point.points[3].x() = NAN;
  expect_error(nan_point, "point 3 is not finite");
  Samples mismatch = sphere;
  mismatch.normals.pop_back();
  expect_error(mismatch, "normals for");
  Samples line, same, flat_sideways;
  for (int i = 0; i < 50; ++i) {
    line.points.emplace_back(0.001f * static_cast<float>(i), 0, 0.1f);
    line.normals.emplace_back(0, 0, -1);
    same.points.emplace_back(0, 0, 0.1f);
    same.normals.emplace_back(0, 0, -1);
    const int row = i / 7, column = i % 7;  // a 7-wide grid in the plane z = 0.1
    flat_sideways.points.emplace_back(0.001f * static_cast<float>(column),
                                      0.001f * static_cast<float>(row), 0.1f);
    flat_sideways.normals.emplace_back(1, 0, 0);
  }
  expect_error(line, "collinear");
  expect_error(same, "coincide");
  expect_error(flat_sideways, "normals lie in that plane");
  PoissonParams deep;
  deep.depth = 11;
  expect_error(sphere, "depth 11", deep);
  PoissonParams hurried;
  hurried.time_budget_s = 1e-6;
  EXPECT_THROW(ReconstructPoisson(sphere.points, sphere.normals, {}, hurried),
               PoissonBudgetExceeded);
}

}  // namespace
}  // namespace keepout
