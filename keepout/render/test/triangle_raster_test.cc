#include "keepout/render/triangle_raster.h"

#include <gtest/gtest.h>

#include "keepout/common/error.h"

namespace keepout {
namespace {

// Two triangles that tile a square share its diagonal without gaps; the nearer of two
// overlapping triangles (larger key) wins; keys interpolate linearly.
TEST(TriangleRasterTest, CoversWithoutGapsAndKeepsTheNearest) {
  TriangleRaster raster(20, 20);
  raster.Draw({2, 2}, {12, 2}, {12, 12}, 1, 1, 1, 0, 1);
  raster.Draw({2, 2}, {12, 12}, {2, 12}, 1, 1, 1, 1, 1);
  int covered = 0;
  for (int y = 0; y < 20; ++y) {
    for (int x = 0; x < 20; ++x) {
      const bool inside = x >= 2 && x <= 12 && y >= 2 && y <= 12;
      EXPECT_EQ(raster.object()[static_cast<std::size_t>(y * 20 + x)] == 1, inside)
          << x << "," << y;
      covered += inside;
    }
  }
  EXPECT_EQ(covered, 121);
  // A nearer triangle over part of it, with a key ramp 2 -> 4 along x.
  raster.Draw({4, 4}, {14, 4}, {4, 14}, 2, 4, 2, 7, 2);
  EXPECT_EQ(raster.id()[5 * 20 + 5], 7);
  EXPECT_NEAR(raster.key()[5 * 20 + 9], 2 + 2 * 5 / 10.0, 1e-12);
  EXPECT_EQ(raster.object()[12 * 20 + 3], 1);  // outside the nearer one
  // A farther triangle changes nothing.
  raster.Draw({0, 0}, {19, 0}, {0, 19}, 0, 0, 0, 9, 3);
  EXPECT_EQ(raster.id()[5 * 20 + 5], 7);
  EXPECT_EQ(raster.object()[0], 3);  // but fills where nothing was
  EXPECT_THROW(TriangleRaster(0, 4), InputError);
}

}  // namespace
}  // namespace keepout
