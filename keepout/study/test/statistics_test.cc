#include "keepout/study/statistics.h"

#include <cmath>
#include <random>
#include <vector>

#include <gtest/gtest.h>

#include "keepout/common/error.h"

namespace keepout {
namespace {

// The worked example of SciPy's `mannwhitneyu` documentation (after Conover): the ages of 5 male
// and 4 female participants. U = 17; exact two-sided p = 0.1111 (14 of 126 arrangements), and
// 0.11134688653314041 by the normal approximation with continuity correction.
TEST(RankSumTest, ReproducesThePublishedWorkedExample) {
  const std::vector<double> males = {19, 22, 16, 29, 24}, females = {20, 11, 17, 12};
  const RankSumResult exact = RankSumTest(males, females, RankSumMethod::kExact);
  EXPECT_DOUBLE_EQ(exact.u_x, 17);
  EXPECT_DOUBLE_EQ(exact.u_y, 3);
  EXPECT_DOUBLE_EQ(exact.w_x, 32);
  EXPECT_TRUE(exact.exact);
  EXPECT_NEAR(exact.p_value, 14.0 / 126.0, 1e-12);
  const RankSumResult normal = RankSumTest(males, females, RankSumMethod::kNormal);
  EXPECT_FALSE(normal.exact);
  EXPECT_NEAR(normal.p_value, 0.11134688653314041, 1e-12);
  EXPECT_NEAR(normal.z, (17 - 10 - 0.5) / std::sqrt(20.0 * 10 / 12), 1e-12);
}

// Brute force: every way of choosing which nx of the pooled values are "x", counting those whose
// rank sum is at least as extreme; and U by counting pairs.
TEST(RankSumTest, TiedExactPValueEqualsEnumeration) {
  const std::vector<double> x = {1, 2, 2, 3, 5}, y = {2, 3, 3, 4, 6, 6};
  std::vector<double> pooled = x;
  pooled.insert(pooled.end(), y.begin(), y.end());
  const std::size_t n = pooled.size(), nx = x.size();
  auto mid_rank = [&](double v) {
    double below = 0, equal = 0;
    for (const double w : pooled) {
      below += w < v ? 1 : 0;
      equal += w == v ? 1 : 0;
    }
    return below + (equal + 1) / 2;
  };
  double observed = 0;
  for (const double v : x) observed += mid_rank(v);
  int total = 0, low = 0, high = 0;
  for (unsigned mask = 0; mask < (1u << n); ++mask) {
    if (static_cast<std::size_t>(__builtin_popcount(mask)) != nx) continue;
    double sum = 0;
    for (std::size_t k = 0; k < n; ++k) {
      if (mask & (1u << k)) sum += mid_rank(pooled[k]);
    }
    ++total;
    low += sum <= observed + 1e-9 ? 1 : 0;
    high += sum >= observed - 1e-9 ? 1 : 0;
  }
  const double expected = std::min(1.0, 2.0 * std::min(low, high) / total);
  const RankSumResult result = RankSumTest(x, y);
  EXPECT_TRUE(result.exact);
  EXPECT_DOUBLE_EQ(result.w_x, observed);
  EXPECT_NEAR(result.p_value, expected, 1e-12);
  double u = 0;
  for (const double a : x) {
    for (const double b : y) u += a > b ? 1.0 : a == b ? 0.5 : 0.0;
  }
  EXPECT_DOUBLE_EQ(result.u_x, u);
}

TEST(RankSumTest, TheNormalApproximationAgreesWithTheExactTestForLargerSamples) {
  std::mt19937 rng(4);
  std::normal_distribution<double> a(0, 1), b(0.6, 1);
  for (int trial = 0; trial < 5; ++trial) {
    std::vector<double> x, y;
    for (int i = 0; i < 25; ++i) {
      x.push_back(std::round(a(rng) * 4) / 4);  // rounded: ties
      y.push_back(std::round(b(rng) * 4) / 4);
    }
    const double exact = RankSumTest(x, y, RankSumMethod::kExact).p_value;
    const double normal = RankSumTest(x, y, RankSumMethod::kNormal).p_value;
    EXPECT_NEAR(normal, exact, 0.01 + 0.05 * exact) << trial;
  }
}

TEST(RankSumTest, IdenticalSamplesAndBadInput) {
  EXPECT_DOUBLE_EQ(RankSumTest({1, 1, 1}, {1, 1}).p_value, 1.0);
  EXPECT_DOUBLE_EQ(RankSumTest({1, 1, 1}, {1, 1}, RankSumMethod::kNormal).p_value, 1.0);
  EXPECT_THROW(RankSumTest({}, {1}), InputError);
  EXPECT_THROW(RankSumTest({1, NAN}, {1}), InputError);
}

// Dallal & Wilkinson (1986)'s analytic approximation to Lilliefors' p-value, valid below 0.1.
double DallalWilkinson(double d, double n) {
  return std::exp(-7.01256 * d * d * (n + 2.78019) + 2.99587 * d * std::sqrt(n + 2.78019) -
                  0.122119 + 0.974598 / std::sqrt(n) + 1.67997 / n);
}

TEST(LillieforsTest, PValuesAgreeWithDallalWilkinsonAndLillieforsTable) {
  int compared = 0;
  for (const double n : {10.0, 20.0}) {
    for (const double d : {0.2, 0.23, 0.26, 0.29}) {
      const double reference = DallalWilkinson(d, n);
      if (reference > 0.1 || reference < 0.003) continue;
      ++compared;
      const double p = LillieforsPValue(d, static_cast<std::size_t>(n));
      EXPECT_NEAR(p, reference, 0.12 * reference + 0.001) << "n " << n << " D " << d;
    }
  }
  EXPECT_GE(compared, 4);
  // Lilliefors (1967), Table 1, 5 % critical values: 0.258 at n = 10, 0.190 at n = 20.
  EXPECT_NEAR(LillieforsPValue(0.258, 10), 0.05, 0.012);
  EXPECT_NEAR(LillieforsPValue(0.190, 20), 0.05, 0.012);
}

TEST(LillieforsTest, TheStatisticIsTheLargestGapToTheNormal) {
  const std::vector<double> values = {2.1, 3.4, 1.9, 5.6, 4.4, 3.3, 2.8, 3.9, 4.1, 2.5};
  const LillieforsResult result = LillieforsTest(values, 1000);
  // Brute force: the empirical CDF against Phi on a fine grid, approached from both sides.
  double mean = 0, ss = 0;
  for (const double v : values) mean += v / 10;
  for (const double v : values) ss += (v - mean) * (v - mean);
  const double s = std::sqrt(ss / 9);
  double d = 0;
  for (double t = 0; t <= 8; t += 1e-5) {
    double below = 0;
    for (const double v : values) below += v <= t ? 0.1 : 0.0;
    d = std::max(d, std::abs(below - NormalCdf((t - mean) / s)));
  }
  EXPECT_NEAR(result.d, d, 1e-4);
}

TEST(LillieforsTest, TellsNormalFromSkewedAndRejectsBadInput) {
  std::mt19937 rng(9);
  std::normal_distribution<double> normal(5, 2);
  std::exponential_distribution<double> skewed(1.0);
  std::vector<double> a, b;
  for (int i = 0; i < 60; ++i) {
    a.push_back(normal(rng));
    b.push_back(skewed(rng));
  }
  EXPECT_GT(LillieforsTest(a, 20000).p_value, 0.05);
  EXPECT_LT(LillieforsTest(b, 20000).p_value, 0.01);
  EXPECT_THROW(LillieforsTest({1, 2, 3}), InputError);
  EXPECT_THROW(LillieforsTest({2, 2, 2, 2}), InputError);
  EXPECT_THROW(LillieforsTest({1, 2, NAN, 4}), InputError);
}

}  // namespace
}  // namespace keepout
