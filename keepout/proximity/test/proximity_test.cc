#include <algorithm>
#include <cmath>
#include <filesystem>
#include <random>
#include <string>

#include <gtest/gtest.h>

#include "keepout/cloud/mesh_io.h"
#include "keepout/common/error.h"
#include "keepout/common/test_utilities/allocation_guard.h"
#include "keepout/proximity/closest_point.h"
#include "keepout/proximity/mesh_index.h"
#include "keepout/proximity/point_set_index.h"

namespace keepout {
namespace {

using V = Eigen::Vector3d;

using testing::AllocationGuard;

// The triangle routine, against an independent check: the answer lies on the triangle, and no
// point of a dense sampling of the triangle is closer.
TEST(ClosestPointTest, TriangleAgainstDenseSampling) {
  std::mt19937 rng(1);
  std::uniform_real_distribution<double> coord(-1, 1);
  for (int trial = 0; trial < 300; ++trial) {
    const V a(coord(rng), coord(rng), coord(rng)), b(coord(rng), coord(rng), coord(rng)),
        c(coord(rng), coord(rng), coord(rng));
    const V p = 2 * V(coord(rng), coord(rng), coord(rng));
    const V q = ClosestPointOnTriangle(p, a, b, c);
    // On the triangle: barycentric coordinates in [0, 1].
    const V n = (b - a).cross(c - a);
    EXPECT_NEAR(n.normalized().dot(q - a), 0.0, 1e-12);
    const double area = n.norm();
    const double wa = (b - q).cross(c - q).norm() / area, wb = (c - q).cross(a - q).norm() / area,
                 wc = (a - q).cross(b - q).norm() / area;
    EXPECT_NEAR(wa + wb + wc, 1.0, 1e-9);
    const double best = (q - p).norm();
    constexpr int kSteps = 60;
    for (int i = 0; i <= kSteps; ++i) {
      for (int j = 0; i + j <= kSteps; ++j) {
        const V s = a + (b - a) * (double(i) / kSteps) + (c - a) * (double(j) / kSteps);
        ASSERT_GE((s - p).norm(), best - 1e-12) << "trial " << trial;
      }
    }
  }
}

TEST(ClosestPointTest, TriangleRegionsInClosedForm) {
  const V a(0, 0, 0), b(1, 0, 0), c(0, 1, 0);
  EXPECT_TRUE(ClosestPointOnTriangle({0.2, 0.3, 0.7}, a, b, c).isApprox(V(0.2, 0.3, 0)));  // face
  EXPECT_EQ(ClosestPointOnTriangle({-1, -1, 0.5}, a, b, c), a);                       // vertex A
  EXPECT_EQ(ClosestPointOnTriangle({2, -0.5, 0}, a, b, c), b);                        // vertex B
  EXPECT_TRUE(ClosestPointOnTriangle({0.5, -2, 1}, a, b, c).isApprox(V(0.5, 0, 0)));  // edge AB
  EXPECT_TRUE(ClosestPointOnTriangle({1, 1, 0}, a, b, c).isApprox(V(0.5, 0.5, 0)));   // edge BC
  // Degenerate: a segment and a point.
  EXPECT_TRUE(ClosestPointOnTriangle({0.5, 1, 0}, a, b, V(2, 0, 0)).isApprox(V(0.5, 0, 0)));
  EXPECT_EQ(ClosestPointOnTriangle({3, 4, 0}, a, a, a), a);
}

std::vector<Eigen::Vector3f> RandomPoints(std::mt19937& rng, std::size_t n) {
  std::uniform_real_distribution<float> coord(-0.05f, 0.05f);
  std::vector<Eigen::Vector3f> points(n);
  for (auto& p : points) p = {coord(rng), coord(rng), 0.08f + coord(rng)};
  return points;
}

TEST(PointSetIndexTest, EqualsBruteForce) {
  std::mt19937 rng(2);
  std::vector<Eigen::Vector3f> points = RandomPoints(rng, 5000);
  points[7] = Eigen::Vector3f(NAN, 0, 0);  // left out
  points[9] = Eigen::Vector3f(0, INFINITY, 0);
  const PointSetIndex index(points);
  EXPECT_EQ(index.size(), points.size() - 2);
  std::uniform_real_distribution<double> coord(-0.08, 0.08);
  for (int q = 0; q < 3000; ++q) {
    const V query =
        q % 10 == 0 ? points[q].cast<double>() : V(coord(rng), coord(rng), 0.08 + coord(rng));
    double best = INFINITY;
    for (const auto& p : points) {
      if (!p.allFinite()) continue;
      const V d = p.cast<double>() - query;
      best = std::min(best, std::sqrt(d.x() * d.x() + d.y() * d.y() + d.z() * d.z()));
    }
    const ClosestPoint answer = index.Nearest(query);
    ASSERT_TRUE(answer.found());
    ASSERT_DOUBLE_EQ(answer.distance, best) << q;
    ASSERT_DOUBLE_EQ((points[answer.index].cast<double>() - query).norm(), best);
    EXPECT_EQ(answer.point, points[answer.index].cast<double>());
  }
}

// A hint (the answer for a nearby earlier query, a random sample, a left-out or out-of-range
// index) changes how soon the nearest sample is found, never its distance.
TEST(PointSetIndexTest, AHintGivesBruteForcesDistance) {
  std::mt19937 rng(21);
  std::vector<Eigen::Vector3f> points = RandomPoints(rng, 4000);
  points[11] = Eigen::Vector3f(NAN, 0, 0);  // left out: as a hint, ignored
  points[12] = points[13];                  // a tie: either may be the answer
  const PointSetIndex index(points);
  const auto brute_force = [&](const V& query) {
    double best = INFINITY;
    for (const auto& p : points) {
      if (p.allFinite()) best = std::min(best, (p.cast<double>() - query).norm());
    }
    return best;
  };
  std::uniform_int_distribution<std::uint32_t> any(0,
                                                   static_cast<std::uint32_t>(points.size()) - 1);
  std::uniform_real_distribution<double> step(-0.002, 0.002), coord(-0.07, 0.07);
  V tool(0, 0, 0.08);
  std::uint32_t previous = ClosestPoint::kNone;
  for (int q = 0; q < 2000; ++q) {
    // A tool wandering through and around the cloud, asking with the last answer as the hint.
    tool += V(step(rng), step(rng), step(rng));
    tool = tool.cwiseMax(V(-0.07, -0.07, 0.01)).cwiseMin(V(0.07, 0.07, 0.15));
    const double best = brute_force(tool);
    const ClosestPoint warm = index.Nearest(tool, previous);
    ASSERT_TRUE(warm.found());
    ASSERT_DOUBLE_EQ(warm.distance, best) << q;
    ASSERT_DOUBLE_EQ((points[warm.index].cast<double>() - tool).norm(), best) << q;
    EXPECT_EQ(warm.point, points[warm.index].cast<double>());
    previous = warm.index;
    const V far(coord(rng), coord(rng), 0.08 + coord(rng));
    const double far_best = brute_force(far);
    for (const std::uint32_t hint :
         {any(rng), std::uint32_t{11}, std::uint32_t{12}, static_cast<std::uint32_t>(points.size()),
          ClosestPoint::kNone}) {
      ASSERT_DOUBLE_EQ(index.Nearest(far, hint).distance, far_best) << q << " hint " << hint;
    }
  }
  // Queried at a sample, with a far hint: the sample itself, at distance 0.
  const ClosestPoint at = index.Nearest(points[100].cast<double>(), 3000);
  EXPECT_EQ(at.distance, 0.0);
  EXPECT_EQ(at.point, points[100].cast<double>());
  EXPECT_FALSE(index.Nearest({NAN, 0, 0}, 5).found());
}

TEST(PointSetIndexTest, KNearestEqualsBruteForce) {
  std::mt19937 rng(12);
  const std::vector<Eigen::Vector3f> points = RandomPoints(rng, 3000);
  const PointSetIndex index(points);
  std::uniform_real_distribution<double> coord(-0.06, 0.06);
  for (int q = 0; q < 300; ++q) {
    const V query(coord(rng), coord(rng), 0.08 + coord(rng));
    std::vector<double> all;
    all.reserve(points.size());
    for (const auto& p : points) all.push_back((p.cast<double>() - query).squaredNorm());
    std::sort(all.begin(), all.end());
    std::uint32_t ids[12];
    double d2[12];
    ASSERT_EQ(index.KNearest(query, 12, ids, d2), 12u);
    for (int i = 0; i < 12; ++i) {
      ASSERT_DOUBLE_EQ(d2[i], all[i]) << q << " " << i;
      ASSERT_DOUBLE_EQ((points[ids[i]].cast<double>() - query).squaredNorm(), d2[i]);
    }
  }
  std::uint32_t ids[4];
  double d2[4];
  EXPECT_EQ(PointSetIndex({Eigen::Vector3f(0, 0, 0), Eigen::Vector3f(1, 0, 0)})
                .KNearest({0, 0, 0}, 4, ids, d2),
            2u);
  EXPECT_EQ(index.KNearest({NAN, 0, 0}, 4, ids, d2), 0u);
}

// Every answer of `index` (one or two threads) is brute force's: the nearest, cold and hinted
// with the last answer, and the k nearest.
void ExpectIndexMatchesBruteForce(const std::vector<Eigen::Vector3f>& points,
                                  const std::vector<V>& queries, const std::string& what) {
  const PointSetIndex one(points, 1), two(points, 2);
  std::uint32_t last = ClosestPoint::kNone;
  std::vector<double> all;
  constexpr std::size_t kK = 9;
  for (std::size_t q = 0; q < queries.size(); ++q) {
    const V& query = queries[q];
    all.clear();
    for (const auto& p : points) {
      if (p.allFinite()) all.push_back((p.cast<double>() - query).squaredNorm());
    }
    const std::size_t k = std::min(kK, all.size());
    std::partial_sort(all.begin(), all.begin() + static_cast<std::ptrdiff_t>(k), all.end());
    const double best = all[0];
    const ClosestPoint cold = one.Nearest(query), warm = two.Nearest(query, last);
    ASSERT_TRUE(cold.found()) << what << " query " << q;
    ASSERT_DOUBLE_EQ(cold.distance * cold.distance, best) << what << " query " << q;
    ASSERT_EQ((points[cold.index].cast<double>() - query).squaredNorm(), best) << what << q;
    ASSERT_EQ((points[warm.index].cast<double>() - query).squaredNorm(), best) << what << q;
    EXPECT_EQ(cold.index, two.Nearest(query).index) << what << q;  // the same tree either way
    last = warm.index;
    std::uint32_t ids[kK];
    double d2[kK];
    ASSERT_EQ(one.KNearest(query, kK, ids, d2), k) << what;
    for (std::size_t i = 0; i < k; ++i) {
      ASSERT_DOUBLE_EQ(d2[i], all[i]) << what << " query " << q << " neighbour " << i;
      ASSERT_DOUBLE_EQ((points[ids[i]].cast<double>() - query).squaredNorm(), d2[i]) << what << q;
    }
  }
}

// Where the oriented boxes earn their keep, and where their bound is the thinnest: a dense wavy
// sheet like tissue (its boxes are as thin as the sheet's curvature makes them), an exactly
// flat patch of it (boxes of zero thickness, but padded), queries along a tool path over it and
// at its very samples.
TEST(PointSetIndexTest, ADenseSheetEqualsBruteForce) {
  std::mt19937 rng(31);
  std::uniform_real_distribution<double> u(-0.02, 0.02);
  const auto height = [](double x, double y) {
    return x > 0.01 ? 0.09 : 0.09 + 0.004 * std::sin(x * 150) * std::cos(y * 110);
  };
  std::vector<Eigen::Vector3f> points(60000);
  for (auto& p : points) {
    const double x = u(rng), y = u(rng);
    p = Eigen::Vector3d(x, y, height(x, y)).cast<float>();
  }
  std::vector<V> queries;
  for (int i = 0; i < 1500; ++i) {
    // Sweeping the sheet, rising and dipping 10 mm about it, as the haptic loop asks.
    const double t = i * 4e-3;
    const double x = 0.019 * std::sin(2.1 * t), y = 0.019 * std::sin(1.3 * t + 1);
    queries.emplace_back(x, y, height(x, y) + 0.01 * std::sin(3.1 * t));
  }
  for (int i = 0; i < 200; ++i) queries.push_back(points[rng() % points.size()].cast<double>());
  for (int i = 0; i < 200; ++i) queries.emplace_back(u(rng), u(rng), 0.09);  // in the flat's plane
  ExpectIndexMatchesBruteForce(points, queries, "sheet");
}

// Sets whose principal axes are undefined or ill-conditioned: all one point, a line, an exact
// plane grid (many ties), tiny clouds far from the origin (the padding's relative term).
TEST(PointSetIndexTest, DegenerateSetsEqualBruteForce) {
  std::mt19937 rng(32);
  std::uniform_real_distribution<double> u(-1, 1);
  std::vector<Eigen::Vector3f> same(500, Eigen::Vector3f(0.01f, 0.02f, 0.1f)), line, grid, far;
  for (int i = 0; i < 3000; ++i) line.emplace_back(0.01f * static_cast<float>(i % 700), 0, 0.1f);
  for (int r = 0; r < 60; ++r) {
    for (int c = 0; c < 60; ++c)
      grid.emplace_back(0.001f * static_cast<float>(c), 0.001f * static_cast<float>(r), 0.1f);
  }
  for (int i = 0; i < 4000; ++i) {
    far.push_back(Eigen::Vector3d(1e4 + 1e-3 * u(rng), -2e4 + 1e-3 * u(rng), 3e3 + 1e-6 * u(rng))
                      .cast<float>());
  }
  // Far out too, along a tilted line with a little spread: axes that float cannot hold exactly.
  std::vector<Eigen::Vector3f> far_line;
  for (int i = 0; i < 4000; ++i) {
    const double t = u(rng);
    far_line.push_back((V(1e4, -2e4, 3e3) + t * V(0.3, 0.5, 0.8) + 0.01 * V(u(rng), u(rng), u(rng)))
                           .cast<float>());
  }
  const auto queries = [&](const std::vector<Eigen::Vector3f>& set, double spread) {
    std::vector<V> q;
    for (int i = 0; i < 300; ++i) {
      const V at = set[rng() % set.size()].cast<double>();
      q.push_back(i % 3 == 0 ? at : at + spread * V(u(rng), u(rng), i % 2 ? 0.0 : u(rng)));
    }
    q.push_back(set[0].cast<double>() + V(0.0005, 0.0005, 0));  // equidistant from four
    return q;
  };
  ExpectIndexMatchesBruteForce(same, queries(same, 0.01), "one point");
  ExpectIndexMatchesBruteForce(line, queries(line, 0.02), "line");
  ExpectIndexMatchesBruteForce(grid, queries(grid, 0.003), "grid");
  ExpectIndexMatchesBruteForce(far, queries(far, 1e-3), "far");
  ExpectIndexMatchesBruteForce(far_line, queries(far_line, 0.02), "far line");
}

// A node is opened unless its box is farther than the best so far by more than the slack for
// rounding (a relative 1e-6 of the squared distance). Here the hint lies in one cluster and the
// nearest sample in another, nearer by only 3e-7 of the squared distance: the box of the nearer
// one must be opened (a slack applied the wrong way round prunes it).
TEST(PointSetIndexTest, AHintBarelyFartherIsStillReplaced) {
  std::vector<Eigen::Vector3f> points(20, Eigen::Vector3f(0.001f, 0, 0));
  points.resize(40, Eigen::Vector3f(-0.001f, 0, 0));
  const PointSetIndex index(points);
  // The root is no leaf: its median split along x puts the clusters in separate leaves.
  ASSERT_GT(index.node_count(), 1u);
  const V query(-7.5e-9, 0, 0.01);
  const double nearer = (points[39].cast<double>() - query).squaredNorm(),
               farther = (points[0].cast<double>() - query).squaredNorm();
  ASSERT_LT(nearer, farther * (1 - 2e-7));
  ASSERT_GT(nearer, farther * (1 - 4e-7));
  const ClosestPoint answer = index.Nearest(query, 3);
  EXPECT_GE(answer.index, 20u);
  EXPECT_DOUBLE_EQ(answer.distance, std::sqrt(nearer));
  std::uint32_t ids[1];
  double d2[1];
  ASSERT_EQ(index.KNearest(query, 1, ids, d2), 1u);
  EXPECT_DOUBLE_EQ(d2[0], nearer);
}

TEST(PointSetIndexTest, EmptyAndNonFiniteGiveNoAnswer) {
  const PointSetIndex empty(std::vector<Eigen::Vector3f>{});
  EXPECT_FALSE(empty.Nearest({0, 0, 0}).found());
  const PointSetIndex nan_only({Eigen::Vector3f::Constant(NAN)});
  EXPECT_FALSE(nan_only.Nearest({0, 0, 0}).found());
  std::mt19937 rng(3);
  const PointSetIndex index(RandomPoints(rng, 100));
  EXPECT_FALSE(index.Nearest({NAN, 0, 0}).found());
  EXPECT_FALSE(index.Nearest({0, -INFINITY, 0}).found());
  EXPECT_TRUE(index.Nearest({1e30, 0, 0}).found());
}

TriangleMesh GridMesh(int n, std::mt19937& rng) {
  // A wavy sheet, like a tissue surface, n x n vertices.
  std::uniform_real_distribution<float> jitter(-0.0002f, 0.0002f);
  TriangleMesh mesh;
  for (int r = 0; r < n; ++r) {
    for (int c = 0; c < n; ++c) {
      const float x = 0.001f * static_cast<float>(c), y = 0.001f * static_cast<float>(r);
      mesh.vertices.emplace_back(x + jitter(rng), y + jitter(rng),
                                 0.08f + 0.003f * std::sin(x * 300) * std::cos(y * 200));
    }
  }
  for (int r = 0; r + 1 < n; ++r) {
    for (int c = 0; c + 1 < n; ++c) {
      const std::uint32_t i = static_cast<std::uint32_t>(r * n + c), right = i + 1,
                          down = i + static_cast<std::uint32_t>(n);
      mesh.triangles.push_back({i, right, down});
      mesh.triangles.push_back({right, down + 1, down});
    }
  }
  return mesh;
}

void ExpectMeshMatchesBruteForce(const TriangleMesh& mesh, std::mt19937& rng, int queries,
                                 double spread) {
  const MeshIndex index(mesh);
  Eigen::AlignedBox3d box;
  for (const auto& v : mesh.vertices) box.extend(v.cast<double>());
  std::uniform_real_distribution<double> unit(0, 1);
  for (int q = 0; q < queries; ++q) {
    const V query = box.min() - spread * box.sizes() +
                    (1 + 2 * spread) * box.sizes().cwiseProduct(V(unit(rng), unit(rng), unit(rng)));
    double best = INFINITY;
    for (const auto& t : mesh.triangles) {
      const V c = ClosestPointOnTriangle(query, mesh.vertices[t[0]].cast<double>(),
                                         mesh.vertices[t[1]].cast<double>(),
                                         mesh.vertices[t[2]].cast<double>());
      best = std::min(best, (c - query).norm());
    }
    const ClosestPoint answer = index.Nearest(query);
    ASSERT_TRUE(answer.found());
    ASSERT_DOUBLE_EQ(answer.distance, best) << q;
    EXPECT_NEAR((answer.point - query).norm(), best, 1e-15);
  }
}

// With a hint (right, wrong, or none at all) and with a relative slack, against brute force; and
// queries on the triangles themselves, where the search stops at the first within 1 nm.
void ExpectHintsAndSlackMatchBruteForce(const TriangleMesh& mesh, std::mt19937& rng) {
  const MeshIndex index(mesh);
  const std::uint32_t n = static_cast<std::uint32_t>(mesh.triangles.size());
  Eigen::AlignedBox3d box;
  for (const auto& v : mesh.vertices) box.extend(v.cast<double>());
  std::uniform_real_distribution<double> unit(0, 1);
  std::uniform_int_distribution<std::uint32_t> any(0, n - 1);
  auto corner = [&](std::uint32_t t, int k) {
    return mesh.vertices[mesh.triangles[t][k]].cast<double>();
  };
  auto brute = [&](const V& q) {
    double best = INFINITY;
    for (std::uint32_t t = 0; t < n; ++t)
      best = std::min(
          best, (ClosestPointOnTriangle(q, corner(t, 0), corner(t, 1), corner(t, 2)) - q).norm());
    return best;
  };
  for (int q = 0; q < 500; ++q) {
    const V query = box.min() - 0.3 * box.sizes() +
                    1.6 * box.sizes().cwiseProduct(V(unit(rng), unit(rng), unit(rng)));
    const double best = brute(query);
    const ClosestPoint plain = index.Nearest(query);
    ASSERT_DOUBLE_EQ(index.Nearest(query, any(rng)).distance, best) << q;
    ASSERT_DOUBLE_EQ(index.Nearest(query, plain.index).distance, best) << q;
    ASSERT_DOUBLE_EQ(index.Nearest(query, n + 5).distance, best) << q;  // ignored
    const ClosestPoint loose = index.Nearest(query, ClosestPoint::kNone, 0.1);
    ASSERT_GE(loose.distance, best - 1e-15) << q;
    ASSERT_LE(loose.distance, 1.1 * best + 1e-15) << q;
    ASSERT_NEAR((loose.point - query).norm(), loose.distance, 1e-15);
    // The point found lies on the triangle named (a node's representative vertex is named by a
    // triangle that has it), so a caller may classify it on that triangle.
    for (const ClosestPoint& found : {plain, loose}) {
      const std::uint32_t t = found.index;
      ASSERT_LT(t, n);
      ASSERT_LE((ClosestPointOnTriangle(found.point, corner(t, 0), corner(t, 1), corner(t, 2)) -
                 found.point)
                    .norm(),
                1e-15)
          << q;
    }
  }
  for (int q = 0; q < 500; ++q) {
    const std::uint32_t t = any(rng);
    double a = unit(rng), b = unit(rng);
    if (a + b > 1) a = 1 - a, b = 1 - b;
    const V on =
        corner(t, 0) + a * (corner(t, 1) - corner(t, 0)) + b * (corner(t, 2) - corner(t, 0));
    ASSERT_LE(index.Nearest(on).distance, MeshIndex::kOnMesh_m) << q;
    ASSERT_LE(index.Nearest(on, any(rng)).distance, MeshIndex::kOnMesh_m) << q;
  }
  // AnyWithin: some triangle within the radius, exactly when the brute-force least distance is.
  int within = 0;
  for (int q = 0; q < 500; ++q) {
    const V query = box.min() - 0.3 * box.sizes() +
                    1.6 * box.sizes().cwiseProduct(V(unit(rng), unit(rng), unit(rng)));
    const double best = brute(query);
    for (const double share : {0.5, 0.999, 1.001, 2.0}) {
      const double radius = share * best;
      const bool expected = best <= radius;
      within += expected;
      ASSERT_EQ(index.AnyWithin(query, radius), expected) << q << " " << share;
      ASSERT_EQ(index.AnyWithin(query, radius, any(rng)), expected) << q << " " << share;
    }
  }
  EXPECT_EQ(within, 1000);
  EXPECT_FALSE(index.AnyWithin(V(NAN, 0, 0), 1.0));
  EXPECT_FALSE(index.AnyWithin(box.center(), -1.0));
}

TEST(MeshIndexTest, HintsAndSlackEqualBruteForce) {
  std::mt19937 rng(8);
  ExpectHintsAndSlackMatchBruteForce(GridMesh(30, rng), rng);
  TriangleMesh soup;
  std::uniform_real_distribution<float> coord(-1, 1);
  for (std::uint32_t t = 0; t < 400; ++t) {
    const Eigen::Vector3f centre(coord(rng), coord(rng), coord(rng));
    for (int k = 0; k < 3; ++k)
      soup.vertices.push_back(centre + 0.2f * Eigen::Vector3f(coord(rng), coord(rng), coord(rng)));
    soup.triangles.push_back({3 * t, 3 * t + 1, 3 * t + 2});
  }
  ExpectHintsAndSlackMatchBruteForce(soup, rng);
}

// Two wavy sheets 0.1 mm apart, tilted (a membrane: each node's slab holds both faces, turned
// opposite ways), and queries at 1 um to 5 mm from them, above, between and below: the slabs and
// the representative vertices only rule nodes out, so the answers are brute force's.
TEST(MeshIndexTest, ThinTiltedSheetsEqualBruteForce) {
  std::mt19937 rng(11);
  TriangleMesh mesh;
  const int n = 40;
  const Eigen::Matrix3f tilt =
      Eigen::AngleAxisf(0.6f, Eigen::Vector3f(1, 2, 0.5f).normalized()).toRotationMatrix();
  for (int sheet = 0; sheet < 2; ++sheet) {
    const auto base = static_cast<std::uint32_t>(mesh.vertices.size());
    for (int r = 0; r < n; ++r) {
      for (int c = 0; c < n; ++c) {
        const float x = 0.0005f * static_cast<float>(c), y = 0.0005f * static_cast<float>(r);
        const float z =
            0.0004f * std::sin(x * 400) * std::cos(y * 300) + 1e-4f * static_cast<float>(sheet);
        mesh.vertices.push_back(tilt * Eigen::Vector3f(x, y, z) + Eigen::Vector3f(0, 0, 0.08f));
      }
    }
    for (int r = 0; r + 1 < n; ++r) {
      for (int c = 0; c + 1 < n; ++c) {
        const std::uint32_t i = base + static_cast<std::uint32_t>(r * n + c), right = i + 1,
                            down = i + static_cast<std::uint32_t>(n);
        // The lower sheet faces the other way, as the far side of a thin solid does.
        if (sheet == 0) {
          mesh.triangles.push_back({i, down, right});
          mesh.triangles.push_back({right, down, down + 1});
        } else {
          mesh.triangles.push_back({i, right, down});
          mesh.triangles.push_back({right, down + 1, down});
        }
      }
    }
  }
  const MeshIndex index(mesh);
  std::uniform_int_distribution<std::size_t> vertex(0, mesh.vertices.size() - 1);
  std::uniform_real_distribution<double> unit(-1, 1);
  const V normal = (tilt * Eigen::Vector3f::UnitZ()).cast<double>();
  for (int q = 0; q < 2000; ++q) {
    const double height = std::pow(10.0, -6 + 2.7 * (unit(rng) + 1) / 2) * (q % 2 ? 1 : -1);
    const V query = mesh.vertices[vertex(rng)].cast<double>() + height * normal +
                    1e-4 * V(unit(rng), unit(rng), unit(rng));
    double best = INFINITY;
    for (const auto& t : mesh.triangles) {
      best = std::min(best, (ClosestPointOnTriangle(query, mesh.vertices[t[0]].cast<double>(),
                                                    mesh.vertices[t[1]].cast<double>(),
                                                    mesh.vertices[t[2]].cast<double>()) -
                             query)
                                .norm());
    }
    ASSERT_DOUBLE_EQ(index.Nearest(query).distance, best) << q;
    const double loose = index.Nearest(query, ClosestPoint::kNone, 0.02).distance;
    ASSERT_GE(loose, best - 1e-15) << q;
    ASSERT_LE(loose, 1.02 * best + 1e-15) << q;
    ASSERT_EQ(index.AnyWithin(query, 0.999 * best), false) << q;
    ASSERT_EQ(index.AnyWithin(query, 1.001 * best), true) << q;
  }
}

TEST(MeshIndexTest, GridMeshEqualsBruteForce) {
  std::mt19937 rng(4);
  ExpectMeshMatchesBruteForce(GridMesh(40, rng), rng, 1000, 0.3);
}

// Above MeshIndex's threshold for a second thread: built on two threads, the index answers every
// query as the one-thread build does (the same triangle, point and distance), and as brute force.
TEST(MeshIndexTest, TwoThreadsBuildTheIndexOneThreadBuilds) {
  std::mt19937 rng(17);
  const TriangleMesh mesh = GridMesh(80, rng);  // 12,482 triangles
  ASSERT_GT(mesh.triangles.size(), 8192u);
  const MeshIndex one(mesh, 1), two(mesh, 2);
  Eigen::AlignedBox3d box;
  for (const auto& v : mesh.vertices) box.extend(v.cast<double>());
  std::uniform_real_distribution<double> unit(0, 1);
  std::uint32_t hint = ClosestPoint::kNone;
  for (int q = 0; q < 3000; ++q) {
    const V query = box.min() - 0.2 * box.sizes() +
                    1.4 * box.sizes().cwiseProduct(V(unit(rng), unit(rng), unit(rng)));
    const double slack = q % 3 == 0 ? 0.1 : 0.0;
    const ClosestPoint a = one.Nearest(query, hint, slack), b = two.Nearest(query, hint, slack);
    ASSERT_EQ(a.index, b.index) << q;
    ASSERT_EQ(a.point, b.point) << q;
    ASSERT_EQ(a.distance, b.distance) << q;
    ASSERT_EQ(one.AnyWithin(query, a.distance * 1.01, hint),
              two.AnyWithin(query, a.distance * 1.01, hint));
    hint = a.index;
  }
  ExpectMeshMatchesBruteForce(mesh, rng, 150, 0.3);  // the default: two threads where there are
}

TEST(MeshIndexTest, TriangleSoupEqualsBruteForce) {
  std::mt19937 rng(5);
  std::uniform_real_distribution<float> coord(-1, 1);
  TriangleMesh soup;
  for (std::uint32_t t = 0; t < 700; ++t) {
    const Eigen::Vector3f centre(coord(rng), coord(rng), coord(rng));
    for (int k = 0; k < 3; ++k)
      soup.vertices.push_back(centre + 0.2f * Eigen::Vector3f(coord(rng), coord(rng), coord(rng)));
    soup.triangles.push_back({3 * t, 3 * t + 1, 3 * t + 2});
  }
  soup.triangles.push_back({0, 0, 1});  // degenerate
  ExpectMeshMatchesBruteForce(soup, rng, 1000, 0.5);
}

TEST(MeshIndexTest, BadMeshesAndQueries) {
  TriangleMesh mesh;
  mesh.vertices = {{0, 0, 0}, {1, 0, 0}, {0, 1, 0}};
  mesh.triangles = {{0, 1, 3}};
  EXPECT_THROW(MeshIndex{mesh}, InputError);
  mesh.triangles = {{0, 1, 2}};
  mesh.vertices[2].x() = NAN;
  EXPECT_THROW(MeshIndex{mesh}, InputError);
  const MeshIndex empty(TriangleMesh{});
  EXPECT_FALSE(empty.Nearest({0, 0, 0}).found());
}

TEST(ProximityTest, TheGuardSeesAllocations) {
  const AllocationGuard guard;
  std::vector<int> values(100);
  EXPECT_GE(guard.allocations(), 1);
}

TEST(ProximityTest, QueriesAllocateNothing) {
  std::mt19937 rng(6);
  const PointSetIndex points(RandomPoints(rng, 20000));
  const MeshIndex mesh(GridMesh(60, rng));
  std::uniform_real_distribution<double> coord(-0.1, 0.1);
  double sum = 0;
  const AllocationGuard guard;
  for (int q = 0; q < 5000; ++q) {
    const V query(coord(rng), coord(rng), 0.08 + coord(rng));
    sum += points.Nearest(query).distance + mesh.Nearest(query).distance;
    std::uint32_t ids[16];
    double d2[16];
    sum += static_cast<double>(points.KNearest(query, 16, ids, d2));
  }
  sum += points.Nearest({NAN, 0, 0}).found() + mesh.Nearest({0, NAN, 0}).found();
  EXPECT_EQ(guard.allocations(), 0);
  EXPECT_GT(sum, 0);
}

TEST(MeshIndexTest, StanfordBunny) {
  const std::filesystem::path path =
      std::filesystem::path(KEEPOUT_SHARED_DATA_DIR) / "stanford-bunny-mesh" / "bunny.ply";
  if (!std::filesystem::exists(path)) GTEST_SKIP() << "shared data absent: " << path;
  const TriangleMesh bunny = ReadPlyMesh(path);
  EXPECT_EQ(bunny.vertices.size(), 8171u);
  EXPECT_EQ(bunny.triangles.size(), 16301u);
  std::mt19937 rng(7);
  ExpectMeshMatchesBruteForce(bunny, rng, 200, 0.2);
}

}  // namespace
}  // namespace keepout
