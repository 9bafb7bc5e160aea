#include "keepout/constraint/keep_out_solid.h"

#include <cmath>
#include <functional>
#include <map>
#include <random>

#include <gtest/gtest.h>

#include "keepout/common/error.h"
#include "keepout/selection/select_points.h"

namespace keepout {
namespace {

using V = Eigen::Vector3d;

const CameraModel kCamera = CameraModel::Pinhole(64, 48, 60, 60, 31.5, 23.5);

// An organised cloud of the surface z = depth(x, y) seen by kCamera: each pixel's ray hits it
// (found by fixed-point iteration, exact for the smooth test surfaces below).
PointCloud SurfaceCloud(const std::function<double(double, double)>& depth) {
  std::vector<Eigen::Vector3f> points;
  for (int r = 0; r < kCamera.height; ++r) {
    for (int c = 0; c < kCamera.width; ++c) {
      const V ray = *kCamera.Unproject(Eigen::Vector2d(c, r));
      double z = 0.1;
      for (int i = 0; i < 60; ++i) z = depth(ray.x() * z, ray.y() * z);
      points.push_back((ray * z).cast<float>());
    }
  }
  return PointCloud::Organized(kCamera.width, kCamera.height, std::move(points));
}

// Independent references: the closest point on a triangle (Ericson, Real-Time Collision
// Detection, 5.1.5) and inside-ness by the parity of a ray's crossings (Moller-Trumbore).
V ClosestOnTriangle(const V& p, const V& a, const V& b, const V& c) {
  const V ab = b - a, ac = c - a, ap = p - a;
  const double d1 = ab.dot(ap), d2 = ac.dot(ap);
  if (d1 <= 0 && d2 <= 0) return a;
  const V bp = p - b;
  const double d3 = ab.dot(bp), d4 = ac.dot(bp);
  if (d3 >= 0 && d4 <= d3) return b;
  const double vc = d1 * d4 - d3 * d2;
  if (vc <= 0 && d1 >= 0 && d3 <= 0) return a + d1 / (d1 - d3) * ab;
  const V cp = p - c;
  const double d5 = ab.dot(cp), d6 = ac.dot(cp);
  if (d6 >= 0 && d5 <= d6) return c;
  const double vb = d5 * d2 - d1 * d6;
  if (vb <= 0 && d2 >= 0 && d6 <= 0) return a + d2 / (d2 - d6) * ac;
  const double va = d3 * d6 - d5 * d4;
  if (va <= 0 && (d4 - d3) >= 0 && (d5 - d6) >= 0)
    return b + (d4 - d3) / ((d4 - d3) + (d5 - d6)) * (c - b);
  const double denom = 1 / (va + vb + vc);
  return a + ab * (vb * denom) + ac * (vc * denom);
}

V Vertex(const TriangleMesh& m, std::uint32_t i) { return m.vertices[i].cast<double>(); }

double BruteDistance(const TriangleMesh& m, const V& p) {
  double best = INFINITY;
  for (const auto& t : m.triangles) {
    best = std::min(
        best, (p - ClosestOnTriangle(p, Vertex(m, t[0]), Vertex(m, t[1]), Vertex(m, t[2]))).norm());
  }
  return best;
}

bool InsideByParity(const TriangleMesh& m, const V& p, const V& dir) {
  int crossings = 0;
  for (const auto& t : m.triangles) {
    const V a = Vertex(m, t[0]), e1 = Vertex(m, t[1]) - a, e2 = Vertex(m, t[2]) - a;
    const V h = dir.cross(e2);
    const double det = e1.dot(h);
    if (std::abs(det) < 1e-18) continue;
    const V s = p - a;
    const double u = s.dot(h) / det;
    if (u < 0 || u > 1) continue;
    const V q = s.cross(e1);
    const double v = dir.dot(q) / det;
    if (v < 0 || u + v > 1) continue;
    if (e2.dot(q) / det > 0) ++crossings;
  }
  return crossings % 2 == 1;
}

// Closed and consistently wound: every directed edge once, and its reverse once.
void ExpectClosedManifold(const TriangleMesh& m) {
  std::map<std::pair<std::uint32_t, std::uint32_t>, int> directed;
  for (const auto& t : m.triangles) {
    for (int i = 0; i < 3; ++i) ++directed[{t[i], t[(i + 1) % 3]}];
  }
  for (const auto& [edge, count] : directed) {
    ASSERT_EQ(count, 1) << "edge " << edge.first << "-" << edge.second
                        << " runs the same way twice";
    ASSERT_EQ(directed.count({edge.second, edge.first}), 1u)
        << "edge " << edge.first << "-" << edge.second << " has no opposite face";
  }
  EXPECT_GT(m.SignedVolume(), 0);  // outward winding
}

// The solid's query against brute force: |d| is the distance to the nearest triangle, the sign
// is the parity of a ray's crossings, c = x - d n lies on the boundary, n is unit.
void ExpectQueriesMatchBruteForce(const TriangleMesh& mesh, const V& centre, double spread,
                                  int count, std::uint64_t seed) {
  const auto volume = MakeKeepOutSolid(mesh);
  std::mt19937_64 rng(seed);
  std::uniform_real_distribution<double> u(-spread, spread);
  int inside = 0, checked = 0;
  for (int i = 0; i < count; ++i) {
    const V x = centre + V(u(rng), u(rng), u(rng));
    const double brute = BruteDistance(mesh, x);
    if (brute < 1e-7) continue;  // on the boundary: the sign is moot
    const bool in = InsideByParity(mesh, x, V(0.31, -0.17, 0.93).normalized());
    const SurfaceQuery q = volume->Query(x);
    ASSERT_NEAR(std::abs(q.d_m), brute, 1e-9) << x.transpose();
    ASSERT_EQ(q.d_m < 0, in) << x.transpose() << " d " << q.d_m;
    ASSERT_NEAR(q.n_C.norm(), 1, 1e-9);
    ASSERT_NEAR(BruteDistance(mesh, q.c_C), 0, 1e-9);
    inside += in;
    ++checked;
  }
  // Both sides were exercised.
  EXPECT_GT(inside, checked / 20);
  EXPECT_LT(inside, checked - checked / 20);
}

std::vector<std::uint32_t> Select(const PointCloud& cloud, const std::vector<Eigen::Vector2d>& px) {
  return SelectPoints(cloud, kCamera, Lasso::FromVertices(px)).indices;
}

TEST(KeepOutSolidTest, AFlatRectangleIsTheFrustumSlabBehindIt) {
  const PointCloud cloud = SurfaceCloud([](double, double) { return 0.1; });
  std::vector<std::uint32_t> indices;
  for (int r = 10; r <= 30; ++r) {
    for (int c = 20; c <= 40; ++c) indices.push_back(r * 64 + c);
  }
  const TriangleMesh mesh = KeepOutSolidMesh(cloud, kCamera, indices, {.thickness_m = 0.02});
  ExpectClosedManifold(mesh);
  // Closed form: a point is inside iff its pixel lies between the outer pixel centres and its
  // depth between 0.1 and 0.12. The signed distance's sign must say so.
  const auto volume = MakeKeepOutSolid(mesh);
  std::mt19937_64 rng(3);
  std::uniform_real_distribution<double> uu(15, 45), vv(5, 35), zz(0.095, 0.125);
  for (int i = 0; i < 3000; ++i) {
    const double z = zz(rng);
    const Eigen::Vector2d px(uu(rng), vv(rng));
    const V x = *kCamera.Unproject(px) * z;
    const double margin = std::min({std::abs(px.x() - 20), std::abs(px.x() - 40),
                                    std::abs(px.y() - 10), std::abs(px.y() - 30)});
    if (margin < 1e-6 || std::abs(z - 0.1) < 1e-6 || std::abs(z - 0.12) < 1e-6) continue;
    const bool in = px.x() > 20 && px.x() < 40 && px.y() > 10 && px.y() < 30 && z > 0.1 && z < 0.12;
    ASSERT_EQ(volume->Query(x).d_m < 0, in) << px.transpose() << " z " << z;
  }
  // Straight behind the centre, 3 mm deep: the top face is nearest (walls are 10+ mm away).
  const V centre = *kCamera.Unproject(Eigen::Vector2d(30, 20));
  const SurfaceQuery q = volume->Query(centre * (0.103 / centre.z()));
  EXPECT_NEAR(q.d_m, -0.003, 1e-6);
  EXPECT_NEAR(q.n_C.z(), -1, 1e-6);
  ExpectQueriesMatchBruteForce(mesh, centre * 0.105 / centre.z(), 0.02, 600, 4);
}

TEST(KeepOutSolidTest, TiltedCurvedAndRidgedSurfacesMatchBruteForce) {
  const std::vector<std::function<double(double, double)>> surfaces = {
      [](double x, double y) { return 0.1 + 0.3 * x - 0.2 * y; },                   // tilted plane
      [](double x, double y) { return 0.08 + 8 * (x * x + y * y); },                // curved cap
      [](double x, double) { return 0.1 + 0.004 * std::abs(std::sin(400 * x)); }};  // ridges
  const std::vector<Eigen::Vector2d> lasso = {{18, 8}, {46, 12}, {44, 36}, {20, 34}};
  for (std::size_t k = 0; k < surfaces.size(); ++k) {
    SCOPED_TRACE(k);
    const PointCloud cloud = SurfaceCloud(surfaces[k]);
    const TriangleMesh mesh = KeepOutSolidMesh(cloud, kCamera, Select(cloud, lasso));
    ExpectClosedManifold(mesh);
    const V centre = *kCamera.Unproject(Eigen::Vector2d(32, 22)) * 0.105;
    ExpectQueriesMatchBruteForce(mesh, centre, 0.02, 300, 10 + k);
  }
}

TEST(KeepOutSolidTest, ConcaveAndSelfIntersectingLassosMatchBruteForce) {
  const PointCloud cloud =
      SurfaceCloud([](double x, double y) { return 0.1 + 0.1 * x + 0.05 * y; });
  const std::vector<std::vector<Eigen::Vector2d>> lassos = {
      {{10, 5}, {50, 5}, {50, 40}, {40, 40}, {40, 15}, {20, 15}, {20, 40}, {10, 40}},  // a U
      {{10, 5}, {50, 40}, {50, 5}, {10, 40}},                                          // a bowtie
      {{32, 2},
       {36, 18},
       {54, 18},
       {40, 28},
       {46, 45},
       {32, 34},
       {18, 45},
       {24, 28},
       {10, 18},
       {28, 18}}};  // a star
  for (std::size_t k = 0; k < lassos.size(); ++k) {
    SCOPED_TRACE(k);
    const TriangleMesh mesh = KeepOutSolidMesh(cloud, kCamera, Select(cloud, lassos[k]));
    ExpectClosedManifold(mesh);
    const V centre = *kCamera.Unproject(Eigen::Vector2d(32, 22)) * 0.105;
    ExpectQueriesMatchBruteForce(mesh, centre, 0.02, 300, 20 + k);
  }
}

TEST(KeepOutSolidTest, HolesInTheCloudAreNotGapsInTheWall) {
  PointCloud cloud = SurfaceCloud([](double, double) { return 0.1; });
  // A 5 x 4 hole without depth in the middle of the selection, and one touching its edge.
  for (int r = 18; r < 22; ++r) {
    for (int c = 28; c < 33; ++c) cloud.points[r * 64 + c].setConstant(NAN);
  }
  const std::vector<Eigen::Vector2d> lasso = {{15, 8}, {48, 8}, {48, 36}, {15, 36}};
  const std::vector<std::uint32_t> selected = Select(cloud, lasso);
  const TriangleMesh mesh = KeepOutSolidMesh(cloud, kCamera, selected);
  ExpectClosedManifold(mesh);
  // Behind the hole is inside the solid, and the hole's surface lies on the plane.
  const auto volume = MakeKeepOutSolid(mesh);
  const V behind_hole = *kCamera.Unproject(Eigen::Vector2d(30, 20)) * 0.104;
  const SurfaceQuery q = volume->Query(behind_hole);
  EXPECT_NEAR(q.d_m, -0.004, 1e-6);
  EXPECT_NEAR(q.n_C.z(), -1, 1e-6);
  // The solid's footprint has no inner boundary: its volume is that of the whole frustum slab.
  std::vector<std::uint32_t> full;
  const PointCloud whole = SurfaceCloud([](double, double) { return 0.1; });
  const TriangleMesh reference = KeepOutSolidMesh(whole, kCamera, Select(whole, lasso));
  EXPECT_NEAR(mesh.SignedVolume(), reference.SignedVolume(), 1e-6 * reference.SignedVolume());
}

TEST(KeepOutSolidTest, PinchedOutlinesAreMendedIntoAManifold) {
  const PointCloud cloud = SurfaceCloud([](double, double) { return 0.1; });
  // Two blocks that touch at one pixel corner (a checkerboard pinch), and diagonal pixel chains.
  std::vector<std::uint32_t> indices;
  for (int r = 10; r <= 20; ++r) {
    for (int c = 10; c <= 20; ++c) indices.push_back(r * 64 + c);
  }
  for (int r = 20; r <= 30; ++r) {
    for (int c = 20; c <= 30; ++c) {
      if (r != 20 || c != 20) indices.push_back(r * 64 + c);
    }
  }
  for (int i = 0; i < 8; ++i) indices.push_back((35 + i) * 64 + 40 + i);
  std::sort(indices.begin(), indices.end());
  indices.erase(std::unique(indices.begin(), indices.end()), indices.end());
  const TriangleMesh mesh = KeepOutSolidMesh(cloud, kCamera, indices);
  ExpectClosedManifold(mesh);
  const V centre = *kCamera.Unproject(Eigen::Vector2d(20, 20)) * 0.105;
  ExpectQueriesMatchBruteForce(mesh, centre, 0.01, 200, 31);
}

// The solid is built in a window round the selection (widened when mending a pinch needs more):
// every first margin gives the mesh the whole image gives, exactly, vertex for vertex.
TEST(KeepOutSolidTest, AWindowRoundTheSelectionGivesTheWholeImagesSolid) {
  PointCloud cloud = SurfaceCloud([](double x, double y) { return 0.1 + 0.2 * x + 0.1 * y * y; });
  for (int r = 30; r < 34; ++r) {
    for (int c = 12; c < 15; ++c) cloud.points[r * 64 + c].setConstant(NAN);  // no depth
  }
  std::mt19937_64 rng(5);
  std::vector<std::vector<std::uint32_t>> selections;
  // A lasso, one with a hole without depth, one along the image's border.
  selections.push_back(Select(cloud, {{18, 8}, {46, 12}, {44, 36}, {20, 34}}));
  selections.push_back(Select(cloud, {{5, 25}, {25, 25}, {25, 40}, {5, 40}}));
  selections.push_back(Select(cloud, {{-1, -1}, {30, -1}, {30, 12}, {-1, 12}}));
  // Pixels picked at random in small blocks, some at the image's edges: pinches everywhere,
  // mended outwards.
  for (int trial = 0; trial < 60; ++trial) {
    const int r0 = trial % 3 == 0 ? 0 : static_cast<int>(rng() % 40);
    const int c0 = trial % 3 == 1 ? 56 : static_cast<int>(rng() % 56);
    std::bernoulli_distribution coin(0.3 + 0.4 * static_cast<double>(trial % 5) / 4);
    std::vector<std::uint32_t> random;
    for (int r = r0; r < std::min(48, r0 + 8); ++r) {
      for (int c = c0; c < std::min(64, c0 + 8); ++c) {
        if (coin(rng) && IsValidCameraPoint(cloud.points[r * 64 + c])) random.push_back(r * 64 + c);
      }
    }
    if (random.size() >= 4) selections.push_back(random);
  }
  int mended_outside = 0;
  for (std::size_t s = 0; s < selections.size(); ++s) {
    SCOPED_TRACE("selection " + std::to_string(s));
    const std::vector<std::uint32_t>& indices = selections[s];
    // The mesh, or the error (a sparse pick may make no 2 x 2 block): the same for every margin.
    auto solid = [&](int margin, TriangleMesh* mesh) -> std::string {
      try {
        *mesh = internal::KeepOutSolidMeshInWindow(cloud, kCamera, indices, {}, margin);
      } catch (const InputError& e) {
        return e.what();
      }
      return "";
    };
    TriangleMesh whole;
    const std::string whole_error = solid(1 << 20, &whole);
    for (const int margin : {1, 2, 4}) {
      TriangleMesh windowed;
      ASSERT_EQ(solid(margin, &windowed), whole_error) << "margin " << margin;
      ASSERT_EQ(windowed.vertices.size(), whole.vertices.size()) << "margin " << margin;
      ASSERT_EQ(windowed.triangles, whole.triangles) << "margin " << margin;
      for (std::size_t v = 0; v < whole.vertices.size(); ++v) {
        ASSERT_EQ(windowed.vertices[v], whole.vertices[v])
            << "margin " << margin << " vertex " << v;
      }
    }
    if (!whole_error.empty()) continue;
    ExpectClosedManifold(whole);
    // Did mending reach beyond the selection's box, into the margin? (In 4,000 random picks it
    // reached one pixel, the narrowest margin's, and never two; a wider reach widens the window.)
    int lo_r = 64, hi_r = -1, lo_c = 64, hi_c = -1;
    for (const std::uint32_t i : indices) {
      lo_r = std::min(lo_r, static_cast<int>(i / 64));
      hi_r = std::max(hi_r, static_cast<int>(i / 64));
      lo_c = std::min(lo_c, static_cast<int>(i % 64));
      hi_c = std::max(hi_c, static_cast<int>(i % 64));
    }
    int reach = 0;
    for (std::size_t v = 0; v < whole.vertices.size() / 2; ++v) {
      const Eigen::Vector2d px = kCamera.Project(whole.vertices[v].cast<double>());
      const int r = static_cast<int>(std::lround(px.y())),
                c = static_cast<int>(std::lround(px.x()));
      reach = std::max({reach, lo_r - r, r - hi_r, lo_c - c, c - hi_c});
    }
    mended_outside += reach >= 1;
  }
  EXPECT_GT(mended_outside, 0) << "no mending reached the margin";
}

TEST(KeepOutSolidTest, UnorganisedPointsAndClosedPatchesGiveTheSameSolid) {
  const PointCloud cloud = SurfaceCloud([](double x, double) { return 0.1 + 0.2 * x; });
  const std::vector<Eigen::Vector2d> lasso = {{18, 8}, {46, 12}, {44, 36}, {20, 34}};
  const std::vector<std::uint32_t> selected = Select(cloud, lasso);
  const TriangleMesh organised = KeepOutSolidMesh(cloud, kCamera, selected);
  std::vector<Eigen::Vector3f> points;
  for (const std::uint32_t i : selected) points.push_back(cloud.points[i]);
  const TriangleMesh unorganised = KeepOutSolidMeshFromPoints(points, kCamera);
  EXPECT_NEAR(unorganised.SignedVolume(), organised.SignedVolume(), 1e-9);
  // The top of the solid, closed again as a patch, is the same solid.
  TriangleMesh top;
  top.vertices.assign(organised.vertices.begin(),
                      organised.vertices.begin() + organised.vertices.size() / 2);
  for (const auto& t : organised.triangles) {
    if (t[0] < top.vertices.size() && t[1] < top.vertices.size() && t[2] < top.vertices.size())
      top.triangles.push_back(t);
  }
  const TriangleMesh closed = CloseSurfacePatch(top);
  ExpectClosedManifold(closed);
  EXPECT_NEAR(closed.SignedVolume(), organised.SignedVolume(), 1e-9);
}

TEST(KeepOutSolidTest, APixelStepIsTheSolidOfEveryNthPixel) {
  // The reference is built by hand: the cloud of pixels (n c, n r) as an image of its own, seen
  // by kCamera's intrinsics over n, and selected by the lasso scaled by 1 / n (the even-odd rule
  // does not change with scale), then the solid at pixel step 1. The second cloud has a hole
  // without depth, which the camera's rays fill.
  const PointCloud intact =
      SurfaceCloud([](double x, double y) { return 0.08 + 8 * (x * x + y * y); });
  PointCloud holed = intact;
  for (int r = 17; r < 24; ++r) {
    for (int c = 27; c < 34; ++c) holed.points[r * 64 + c].setConstant(NAN);
  }
  const std::vector<Eigen::Vector2d> lasso = {{17, 7}, {47, 11}, {44, 37}, {33, 24}, {19, 35}};
  for (const PointCloud* cloud : {&intact, static_cast<const PointCloud*>(&holed)}) {
    const std::vector<std::uint32_t> selected = Select(*cloud, lasso);
    const TriangleMesh full = KeepOutSolidMesh(*cloud, kCamera, selected);
    std::map<std::array<float, 3>, int> full_vertices;
    for (const Eigen::Vector3f& v : full.vertices) full_vertices[{v.x(), v.y(), v.z()}] = 1;
    for (const int n : {2, 3}) {
      SCOPED_TRACE(testing::Message() << "step " << n << (cloud == &holed ? ", holed" : ""));
      const int width = (kCamera.width + n - 1) / n, height = (kCamera.height + n - 1) / n;
      const CameraModel coarse_camera = CameraModel::Pinhole(
          width, height, kCamera.fx / n, kCamera.fy / n, kCamera.cx / n, kCamera.cy / n);
      std::vector<Eigen::Vector3f> points;
      for (int r = 0; r < height; ++r) {
        for (int c = 0; c < width; ++c) {
          points.push_back(cloud->points[(r * n) * kCamera.width + c * n]);
        }
      }
      const PointCloud coarse = PointCloud::Organized(width, height, std::move(points));
      std::vector<Eigen::Vector2d> scaled;
      for (const Eigen::Vector2d& px : lasso) scaled.push_back(px / n);
      const TriangleMesh reference = KeepOutSolidMesh(
          coarse, coarse_camera,
          SelectPoints(coarse, coarse_camera, Lasso::FromVertices(scaled)).indices);

      const TriangleMesh stepped = KeepOutSolidMesh(*cloud, kCamera, selected, {.pixel_step = n});
      ASSERT_EQ(stepped.vertices.size(), reference.vertices.size());
      ASSERT_EQ(stepped.triangles, reference.triangles);
      for (std::size_t v = 0; v < stepped.vertices.size(); ++v) {
        ASSERT_EQ(stepped.vertices[v], reference.vertices[v]) << v;
        // Without holes every vertex, top and bottom, is one of the full solid's: the same
        // cloud point, pushed along the same ray.
        const Eigen::Vector3f& p = stepped.vertices[v];
        if (cloud == &intact) {
          ASSERT_EQ(full_vertices.count({p.x(), p.y(), p.z()}), 1u) << v;
        }
      }
      ExpectClosedManifold(stepped);
      EXPECT_LT(stepped.triangles.size() * (n * n - 1), full.triangles.size() * n * n / 2)
          << "about n^2 times fewer triangles";
      const V centre = *kCamera.Unproject(Eigen::Vector2d(32, 22)) * 0.095;
      ExpectQueriesMatchBruteForce(stepped, centre, 0.02, 300, 40 + n);
    }
  }
}

TEST(KeepOutSolidTest, BadInputIsAnErrorThatSaysWhy) {
  const PointCloud cloud = SurfaceCloud([](double, double) { return 0.1; });
  auto message = [](const std::function<void()>& f) {
    try {
      f();
    } catch (const InputError& e) {
      return std::string(e.what());
    }
    return std::string("no error");
  };
  EXPECT_NE(message([&] { KeepOutSolidMesh(cloud, kCamera, {5000000}); }).find("out of range"),
            std::string::npos);
  EXPECT_NE(message([&] { KeepOutSolidMesh(cloud, kCamera, {100}); }).find("no 2x2"),
            std::string::npos);
  EXPECT_NE(message([&] {
              KeepOutSolidMesh(cloud, kCamera, {100, 101}, {.thickness_m = -1});
            }).find("thickness"),
            std::string::npos);
  for (const int step : {0, 17}) {
    EXPECT_EQ(message([&] {
                KeepOutSolidMesh(cloud, kCamera, {100, 101}, {.pixel_step = step});
              }),
              "haptics.pixel_step must be a whole number in [1, 16], got " + std::to_string(step));
  }
  // Four pixels that are a 2x2 block, but one pixel of the pixel step 2 grid.
  EXPECT_EQ(message([&] {
              KeepOutSolidMesh(cloud, kCamera, {100, 101, 164, 165}, {.pixel_step = 2});
            }),
            "keep-out solid: the selection (4 points, 1 of them on the pixel_step 2 grid; "
            "pixel_step 1 uses them all) covers no 2x2 block of pixels: draw a larger area");
  PointCloud holes = cloud;
  holes.points[100].setConstant(NAN);
  EXPECT_NE(message([&] { KeepOutSolidMesh(holes, kCamera, {100}); }).find("not a valid point"),
            std::string::npos);
  EXPECT_NE(message([&] {
              KeepOutSolidMesh(PointCloud::Unorganized(cloud.points), kCamera, {1});
            }).find("not organised"),
            std::string::npos);
  EXPECT_NE(message([&] {
              KeepOutSolidMeshFromPoints({Eigen::Vector3f(0, 0, -1)}, kCamera);
            }).find("projects into"),
            std::string::npos);
}

}  // namespace
}  // namespace keepout
