#include "keepout/selection/lasso_raster.h"

#include <cmath>
#include <random>
#include <stdexcept>

#include "lasso_generators.h"
#include <gtest/gtest.h>

#include "keepout/selection/pnpoly.h"

namespace keepout {
namespace {

using V = Eigen::Vector2d;

// Every answer of the raster must equal PNPOLY's, on random points, on pixel centres, on the
// vertices themselves and on points along the edges.
void ExpectAgreesWithPnpoly(const Lasso& lasso, int width, int height, std::mt19937& rng) {
  const LassoRaster raster(lasso, width, height);
  const auto& vs = lasso.vertices();
  auto check = [&](double u, double v) {
    ASSERT_EQ(raster.Contains(u, v), PnpolyContains(vs.data(), vs.size(), u, v))
        << "at (" << u << ", " << v << ") with " << vs.size() << " vertices";
  };
  std::uniform_real_distribution<double> u(-0.2 * width, 1.2 * width),
      v(-0.2 * height, 1.2 * height);
  for (int i = 0; i < 20000; ++i) check(u(rng), v(rng));
  for (int r = -2; r < height + 2; r += 3) {
    for (int c = -2; c < width + 2; c += 3) check(c, r);
  }
  std::uniform_real_distribution<double> t(0, 1);
  for (std::size_t i = 0; i < vs.size(); ++i) {
    const V& a = vs[i];
    const V& b = vs[(i + 1) % vs.size()];
    check(a.x(), a.y());
    for (int k = 0; k < 5; ++k) {
      const V p = a + t(rng) * (b - a);
      check(p.x(), p.y());
      check(std::nextafter(p.x(), 1e9), p.y());
      check(std::nextafter(p.x(), -1e9), p.y());
    }
  }
}

TEST(LassoRasterTest, StarLassosAgreeWithPnpoly) {
  std::mt19937 rng(1);
  for (int trial = 0; trial < 30; ++trial) {
    const int n = 3 + trial * 17;
    ExpectAgreesWithPnpoly(Lasso::FromVertices(testing::StarLasso(rng, n, {320, 240}, 20, 230)),
                           640, 480, rng);
  }
}

TEST(LassoRasterTest, SpikyLassosAgreeWithPnpoly) {
  std::mt19937 rng(2);
  for (int trial = 0; trial < 20; ++trial) {
    ExpectAgreesWithPnpoly(
        Lasso::FromVertices(testing::SpikyLasso(rng, 40 + 20 * trial, {300, 250}, 260)), 640, 480,
        rng);
  }
}

TEST(LassoRasterTest, SelfIntersectingScribblesAgreeWithPnpoly) {
  std::mt19937 rng(3);
  for (int trial = 0; trial < 30; ++trial) {
    ExpectAgreesWithPnpoly(
        Lasso::FromVertices(testing::ScribbleLasso(rng, 5 + 7 * trial, {-50, -40}, {690, 520})),
        640, 480, rng);
  }
}

TEST(LassoRasterTest, IntegerVertexLassosAgreeWithPnpoly) {
  std::mt19937 rng(4);
  for (int trial = 0; trial < 40; ++trial) {
    auto vertices = testing::IntegerLasso(rng, 3 + trial, 64, 48);
    if (Lasso::Problem(vertices)) continue;
    ExpectAgreesWithPnpoly(Lasso::FromVertices(vertices), 64, 48, rng);
  }
}

TEST(LassoRasterTest, CellsAreClassifiedByTheirWholeArea) {
  // An independent look at the fill: every point of a cell not marked boundary must have the
  // cell's answer under PNPOLY.
  std::mt19937 rng(5);
  const Lasso lasso = Lasso::FromVertices(testing::StarLasso(rng, 60, {100, 80}, 10, 75));
  const LassoRaster raster(lasso, 200, 160);
  std::uniform_real_distribution<double> offset(-0.5, 0.5);
  std::size_t trusted = 0;
  for (int row = 0; row < raster.rows(); ++row) {
    for (int col = 0; col < raster.cols(); ++col) {
      const auto code = raster.cell(col, row);
      if (code == LassoRaster::kBoundary) continue;
      ++trusted;
      for (int k = 0; k < 4; ++k) {
        const double u = raster.col0() + col + offset(rng), v = raster.row0() + row + offset(rng);
        ASSERT_EQ(code == LassoRaster::kInside,
                  PnpolyContains(lasso.vertices().data(), lasso.size(), u, v));
      }
    }
  }
  EXPECT_GT(trusted, raster.CountCells(LassoRaster::kBoundary));
  EXPECT_GT(raster.CountCells(LassoRaster::kInside), 1000u);
}

TEST(LassoRasterTest, HugeAndOffImageLassosStayExact) {
  std::mt19937 rng(6);
  ExpectAgreesWithPnpoly(Lasso::FromVertices({{-1e12, -3e11}, {2e12, 5}, {300, 4e11}}), 640, 480,
                         rng);
  ExpectAgreesWithPnpoly(Lasso::FromVertices({{-100, 100}, {200, -50}, {900, 600}, {100, 700}}),
                         640, 480, rng);
  // Edges wholly above, below, left and right of the image, 1e12 px and (near the limit) 9e14 px
  // away: their row range must come out empty, not as an out-of-range conversion (this square
  // segfaulted `keepout select`).
  for (const double far : {1e12, 9e14}) {
    ExpectAgreesWithPnpoly(
        Lasso::FromVertices({{-far, -far}, {far, -far}, {far, far}, {-far, far}}), 640, 480, rng);
    ExpectAgreesWithPnpoly(Lasso::FromVertices({{100, 100}, {500, -far}, {600, 400}, {300, far}}),
                           640, 480, rng);
  }
  const LassoRaster outside(Lasso::FromVertices({{700, 10}, {900, 10}, {800, 100}}), 640, 480);
  EXPECT_TRUE(outside.grid_empty());
}

// A position error e: a position q within e (in u and in v) of a point p classifies as p's
// answer, or as boundary (and the exact test then runs at p). Checked at points on and near the
// edges, where it matters; a raster built without the error must get some of them wrong, or the
// check could not fail.
TEST(LassoRasterTest, APositionErrorKeepsPerturbedPositionsExact) {
  std::mt19937 rng(7);
  constexpr double kError = 0.02;
  const auto misclassified = [&](const Lasso& lasso, const LassoRaster& raster) {
    const auto& vs = lasso.vertices();
    std::uniform_real_distribution<double> t(0, 1), near(-3 * kError, 3 * kError),
        shift(-kError, kError);
    int wrong = 0;
    for (std::size_t i = 0; i < vs.size(); ++i) {
      const V& a = vs[i];
      const V& b = vs[(i + 1) % vs.size()];
      for (int k = 0; k < 200; ++k) {
        const V p = a + t(rng) * (b - a) + V(near(rng), near(rng));
        const V q = p + V(shift(rng), shift(rng));
        const LassoRaster::Cell code = raster.Classify(q.x(), q.y());
        if (code == LassoRaster::kBoundary) continue;
        wrong +=
            (code == LassoRaster::kInside) != PnpolyContains(vs.data(), vs.size(), p.x(), p.y());
      }
    }
    return wrong;
  };
  int wrong_without = 0;
  for (int trial = 0; trial < 10; ++trial) {
    const Lasso lasso =
        Lasso::FromVertices(testing::StarLasso(rng, 5 + 20 * trial, {320, 240}, 20, 260));
    EXPECT_EQ(misclassified(lasso, LassoRaster(lasso, 640, 480, kError)), 0) << "trial " << trial;
    wrong_without += misclassified(lasso, LassoRaster(lasso, 640, 480));
  }
  EXPECT_GT(wrong_without, 0);
}

TEST(LassoRasterTest, APositionErrorOutsideZeroToOnePixelIsAProgrammingError) {
  const Lasso lasso = Lasso::FromVertices({{10, 10}, {100, 10}, {50, 80}});
  for (const double bad : {-1e-9, 1.0, double{NAN}, double{INFINITY}}) {
    EXPECT_THROW(LassoRaster(lasso, 640, 480, bad), std::invalid_argument) << bad;
  }
  EXPECT_NO_THROW(LassoRaster(lasso, 640, 480, 0.5));
}

}  // namespace
}  // namespace keepout
