#include "keepout/constraint/surface_proxy.h"

#include <cmath>
#include <cstdio>
#include <memory>
#include <random>

#include <gtest/gtest.h>

#include "keepout/common/test_utilities/allocation_guard.h"
#include "keepout/constraint/keep_out_solid.h"

namespace keepout {
namespace {

using V = Eigen::Vector3d;

const CameraModel kCamera = CameraModel::Pinhole(64, 48, 60, 60, 31.5, 23.5);
constexpr double kTop = 0.1;  // the surface's depth

// The keep-out solid behind a flat patch at z = 0.1 over pixel columns 20-40, rows 10-30, 20 mm
// deep. Its left wall is the plane through the camera centre and pixel column 20: x = a z.
std::unique_ptr<MeshVolume> Box() {
  std::vector<Eigen::Vector3f> points;
  for (int r = 0; r < kCamera.height; ++r) {
    for (int c = 0; c < kCamera.width; ++c)
      points.push_back((*kCamera.Unproject(Eigen::Vector2d(c, r)) * kTop).cast<float>());
  }
  const PointCloud cloud = PointCloud::Organized(64, 48, std::move(points));
  std::vector<std::uint32_t> indices;
  for (int r = 10; r <= 30; ++r) {
    for (int c = 20; c <= 40; ++c) indices.push_back(r * 64 + c);
  }
  return MakeKeepOutSolid(KeepOutSolidMesh(cloud, kCamera, indices));
}
const double kWallSlope = (20 - 31.5) / 60.0;                              // x / z on the wall
const V kWallOut = V(-1, 0, kWallSlope).normalized();                      // out of the solid
double WallGap(const V& p) { return (kWallSlope * p.z() - p.x()) / std::hypot(1.0, kWallSlope); }

// The tool's path, one tick at a time, and the proxy's answer at its end.
V Track(SurfaceProxy& proxy, const SafetyVolume& volume, const V& from, const V& to, int ticks,
        double offset = 0) {
  for (int i = 0; i <= ticks; ++i) proxy.Follow(volume, from + (to - from) * i / ticks, offset);
  return proxy.position();
}

TEST(SurfaceProxyTest, FreeItIsTheToolPoint) {
  const auto box = Box();
  SurfaceProxy proxy;
  const V p = Track(proxy, *box, V(0, 0, 0.09), V(0.003, 0.002, 0.095), 50);
  EXPECT_EQ(p, V(0.003, 0.002, 0.095));
}

TEST(SurfaceProxyTest, BarelyInsideTheTopItIsTheClosestPoint) {
  const auto box = Box();
  SurfaceProxy proxy;
  // In through the top, obliquely: it slides to the foot of the tool on the face.
  const V tool(0.001, -0.001, kTop + 0.0005);
  const V p = Track(proxy, *box, V(-0.002, 0.001, 0.097), tool, 40);
  const SurfaceQuery nearest = box->Query(tool);
  EXPECT_NEAR((p - nearest.c_C).norm(), 0, 2e-6);  // the contact tolerance, 1 um
  EXPECT_NEAR((p - V(tool.x(), tool.y(), kTop)).norm(), 0, 2e-6);
}

TEST(SurfaceProxyTest, AToolCrossingAWallAtTissueLevelIsPushedBackThroughTheWall) {
  const auto box = Box();
  // 0.3 mm below the surface, moving sideways into the solid through its left wall, 1 mm in.
  const double z = kTop + 0.0003;
  const V outside(kWallSlope * z - 0.002, 0, z), inside(kWallSlope * z + 0.001, 0, z);
  SurfaceProxy proxy;
  const V p = Track(proxy, *box, outside, inside, 100);
  // The nearest boundary point is on the top (0.3 mm), and would push up; the proxy stays on the
  // wall, where the tool came in.
  const SurfaceQuery nearest = box->Query(inside);
  EXPECT_LT(nearest.n_C.z(), -0.99);
  EXPECT_NEAR(WallGap(p), 0, 2e-6);
  const V push = p - inside;
  EXPECT_NEAR(push.normalized().dot(kWallOut), 1, 1e-5);
  EXPECT_NEAR(push.norm(), -WallGap(inside), 2e-6);
  const V f = ProxyForce(p, inside, V::Zero(), ForceLawParams{});
  EXPECT_LT(f.x(), 0);
  EXPECT_LT(std::abs(f.z()), 0.25 * std::abs(f.x()));  // lateral, not lifting
}

TEST(SurfaceProxyTest, DeeperInItDoesNotPopThroughWhenTheNearestFaceFlips) {
  const auto box = Box();
  // 1 mm below the surface, 4 mm and then 8 mm in: the top face is nearer (1 mm) than the wall.
  // The wall leans with the camera ray, so a sideways push slides the proxy up it (0.19 of the
  // depth); it stops at the top edge instead of sliding over onto the top.
  const double z = kTop + 0.001;
  const V outside(kWallSlope * z - 0.001, 0.002, z), deep(kWallSlope * z + 0.004, 0.002, z),
      deeper(kWallSlope * z + 0.008, 0.002, z);
  SurfaceProxy proxy;
  const V p = Track(proxy, *box, outside, deep, 300);
  EXPECT_LT(box->Query(deep).n_C.z(), -0.99);  // nearest: the top
  EXPECT_NEAR(WallGap(p), 0, 2e-6);
  EXPECT_GT(p.z(), kTop);
  EXPECT_NEAR((p - deep).normalized().dot(kWallOut), 1, 1e-5);
  // Deeper: the foot on the wall would lie above the top; the proxy rests on the wall at the
  // edge, still pushing out through the wall (and up), never from the top alone.
  const V q = Track(proxy, *box, deep, deeper, 300);
  EXPECT_NEAR(WallGap(q), 0, 2e-6);
  EXPECT_GT(q.z(), kTop - 1e-4);
  EXPECT_LT(q.z(), kTop + 1e-4);
  const V push = (q - deeper).normalized();
  EXPECT_LT(push.x(), -0.95);
}

TEST(SurfaceProxyTest, ItSlidesAlongTheFaceAndOverTheEdge) {
  const auto box = Box();
  SurfaceProxy proxy;
  // Pressed 1 mm into the top and dragged sideways: the proxy stays above the tool on the face.
  const V a(0.0, 0.0, kTop - 0.001), b(0.0, 0.0, kTop + 0.001), c(0.004, 0.001, kTop + 0.001);
  Track(proxy, *box, a, b, 20);
  const V p = Track(proxy, *box, b, c, 200);
  EXPECT_NEAR((p - V(c.x(), c.y(), kTop)).norm(), 0, 2e-6);
  // Back out and away over the edge of the left wall: free again.
  const V away(kWallSlope * 0.1 - 0.003, 0, 0.105);
  EXPECT_EQ(Track(proxy, *box, c, V(c.x(), c.y(), 0.095), 10), V(c.x(), c.y(), 0.095));
  EXPECT_EQ(Track(proxy, *box, V(c.x(), c.y(), 0.095), away, 50), away);
}

TEST(SurfaceProxyTest, SeatingInsideTakesTheNearestExteriorPoint) {
  const auto box = Box();
  SurfaceProxy proxy;
  const V tool(0.001, 0.0, kTop + 0.002);
  proxy.Seat(*box, tool, 0);
  EXPECT_NEAR((proxy.position() - V(0.001, 0, kTop)).norm(), 0, 1e-8);  // 0.1 as a float
  // With an offset (margin plus tool radius) the grown solid's boundary.
  proxy.Seat(*box, tool, 0.0005);
  EXPECT_NEAR((proxy.position() - V(0.001, 0, kTop - 0.0005)).norm(), 0, 1e-8);
}

// A walk in and out of the solid, near and far, with a 0.3 mm offset, against the volume's own
// exact query: the proxy is the tool point whenever that is outside, its clearance bound is never
// more than the grown distance at the proxy, a bound it calls exact (a free proxy's cheap
// search with a slack, or a refresh) is at least 1 - slack of it, and its bound on the tool
// point's depth is never more than the depth.
TEST(SurfaceProxyTest, ItsBoundsHoldAgainstTheExactDistance) {
  const auto box = Box();
  constexpr double kOffset = 0.0003;
  constexpr double kSlack = SurfaceProxy::kClearanceSlack;
  SurfaceProxy proxy;
  int outside = 0, checked_exact = 0, deep_bounded = 0;
  std::mt19937 rng(7);
  std::uniform_real_distribution<double> jump(-0.002, 0.002);
  V x(0, 0, 0.09);
  for (int tick = 0; tick < 9000; ++tick) {
    const double t = tick * 1e-3;
    if (tick < 6000) {
      // Loops round the left wall and the top at up to 40 mm/s, 6 mm in to 9 mm out.
      x = V(-0.0105 + 0.0075 * std::sin(2 * M_PI * 0.4 * t), 0.004 * std::sin(2 * M_PI * 0.23 * t),
            kTop - 0.0015 + 0.0045 * std::sin(2 * M_PI * 0.31 * t + 1));
    } else {
      // Then jumps of up to 3.5 mm, kept near the left wall and the top: most outrun the bound.
      x += V(jump(rng), jump(rng), jump(rng));
      x = x.cwiseMax(V(-0.02, -0.006, kTop - 0.009)).cwiseMin(V(-0.004, 0.006, kTop + 0.004));
    }
    proxy.Follow(*box, x, kOffset);
    const double g_tool = box->Query(x).d_m - kOffset;
    if (g_tool > 1e-9) {
      ++outside;
      ASSERT_EQ(proxy.position(), x) << t;
    }
    // Its bound on the tool point's depth (from a query, the last tick's less the motion, or a
    // ball clear of the boundary) is never more than the depth.
    if (proxy.tool_depth_bound() > 0) {
      ASSERT_LE(proxy.tool_depth_bound(), -g_tool + 1e-12) << t;
      deep_bounded += proxy.tool_depth_bound() < -g_tool - 1e-7;
    }
    const double g = box->Query(proxy.position()).d_m - kOffset;
    ASSERT_LE(proxy.clearance_bound(), std::max(g, 0.0) + 1e-12) << t;
    if (proxy.clearance_exact() && g > 1e-6) {
      ++checked_exact;
      ASSERT_GE(proxy.clearance_bound(), (1 - kSlack) * g - 1e-12) << t;
    }
    if (tick % 97 == 0) {  // seldom, so that the free proxy's own searches are seen too
      const double refreshed = proxy.RefreshClearance(*box, kOffset, kSlack);
      if (std::isfinite(refreshed)) {
        ASSERT_LE(refreshed, std::max(g, 0.0) + 1e-12) << t;
        ASSERT_GE(refreshed, (1 - kSlack) * g - 1e-12) << t;
      }
    }
  }
  EXPECT_GT(outside, 2000);
  EXPECT_GT(checked_exact, 500);
  EXPECT_GT(deep_bounded, 500);
  std::printf("%d ticks outside, %d exact clearance bounds and %d depth bounds checked\n",
              outside, checked_exact, deep_bounded);
}

TEST(SurfaceProxyTest, FollowingAllocatesNothing) {
  const auto box = Box();
  SurfaceProxy proxy;
  const testing::AllocationGuard guard;
  for (int i = 0; i < 2000; ++i) {
    const double s = i / 2000.0;
    proxy.Follow(*box, V(-0.02 + 0.03 * s, 0.001 * std::sin(40 * s), 0.098 + 0.004 * s), 0.0002);
  }
  proxy.Follow(*box, V(NAN, 0, 0), 0);
  EXPECT_EQ(guard.allocations(), 0);
}

}  // namespace
}  // namespace keepout
