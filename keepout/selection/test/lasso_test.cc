#include "keepout/selection/lasso.h"

#include <cmath>

#include <gtest/gtest.h>

#include "keepout/common/error.h"

namespace keepout {
namespace {

using V = Eigen::Vector2d;

void ExpectRejected(const std::vector<V>& vertices, const std::string& words) {
  const auto problem = Lasso::Problem(vertices);
  ASSERT_TRUE(problem.has_value());
  EXPECT_NE(problem->find(words), std::string::npos) << *problem;
  try {
    Lasso::FromVertices(vertices);
    ADD_FAILURE() << "expected InputError";
  } catch (const InputError& e) {
    EXPECT_EQ(std::string(e.what()), *problem);
  }
}

TEST(LassoTest, DropsRepeatedAndClosingVertices) {
  const Lasso lasso = Lasso::FromVertices({{0, 0}, {0, 0}, {10, 0}, {10, 10}, {10, 10}, {0, 0}});
  EXPECT_EQ(lasso.size(), 3u);
  EXPECT_EQ(lasso.min_corner(), V(0, 0));
  EXPECT_EQ(lasso.max_corner(), V(10, 10));
}

TEST(LassoTest, RejectsDegenerateLassos) {
  ExpectRejected({}, "0 distinct vertices");
  ExpectRejected({{1, 1}, {1, 1}, {1, 1}}, "1 distinct vertices");
  ExpectRejected({{1, 1}, {5, 5}, {1, 1}, {5, 5}}, "distinct vertices");
  ExpectRejected({{0, 0}, {5, 5}, {10, 10}, {2, 2}}, "almost no area");
  ExpectRejected({{0, 0}, {100, 0}, {50, 0.001}}, "almost no area");
  ExpectRejected({{0, 0}, {NAN, 3}, {4, 4}}, "vertex 1 is not finite");
  ExpectRejected({{0, 0}, {3, 3}, {4, INFINITY}}, "vertex 2 is not finite");
  ExpectRejected({{0, 0}, {1e300, 3}, {4, 4}}, "vertex 1 (1e+300, 3) is beyond");
}

TEST(LassoTest, AcceptsSelfIntersectingFigureEight) {
  // A symmetric figure eight has zero signed area, but two lobes of area 25 each.
  const std::vector<V> eight = {{0, 0}, {10, 10}, {10, 0}, {0, 10}};
  EXPECT_FALSE(Lasso::Problem(eight).has_value());
  EXPECT_GT(Lasso::FanArea(eight), 1.0);
}

TEST(LassoTest, FanAreaOfConvexPolygonIsItsArea) {
  EXPECT_DOUBLE_EQ(Lasso::FanArea({{0, 0}, {4, 0}, {4, 3}, {0, 3}}), 12.0);
}

}  // namespace
}  // namespace keepout
