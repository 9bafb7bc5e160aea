#include "keepout/study/statistics.h"

#include <algorithm>
#include <cmath>
#include <numeric>
#include <random>
#include <string>
#include <utility>

#include "keepout/common/error.h"

namespace keepout {
namespace {

void CheckFinite(const std::vector<double>& values, const char* name) {
  for (std::size_t i = 0; i < values.size(); ++i) {
    if (!std::isfinite(values[i])) {
      throw InputError(std::string(name) + " value " + std::to_string(i) + " is not finite");
    }
  }
}

// Sorted values, standardised by the sample mean and standard deviation: D against Phi.
double KolmogorovD(std::vector<double>& values) {
  const auto n = static_cast<double>(values.size());
  const double mean = std::accumulate(values.begin(), values.end(), 0.0) / n;
  double ss = 0;
  for (const double v : values) ss += (v - mean) * (v - mean);
  const double s = std::sqrt(ss / (n - 1));
  std::sort(values.begin(), values.end());
  double d = 0;
  for (std::size_t i = 0; i < values.size(); ++i) {
    const double f = NormalCdf((values[i] - mean) / s);
    d = std::max({d, static_cast<double>(i + 1) / n - f, f - static_cast<double>(i) / n});
  }
  return d;
}

}  // namespace

double NormalCdf(double z) { return 0.5 * std::erfc(-z / std::sqrt(2.0)); }

RankSumResult RankSumTest(const std::vector<double>& x, const std::vector<double>& y,
                          RankSumMethod method) {
  if (x.empty() || y.empty()) {
    throw InputError("rank-sum test: both samples need at least one value (got " +
                     std::to_string(x.size()) + " and " + std::to_string(y.size()) + ")");
  }
  CheckFinite(x, "rank-sum test: first sample");
  CheckFinite(y, "rank-sum test: second sample");
  const std::size_t nx = x.size(), ny = y.size(), n = nx + ny;
  // Mid-ranks of the pooled values, and the tie groups' sizes.
  std::vector<std::pair<double, bool>> pooled;  // value, from x
  pooled.reserve(n);
  for (const double v : x) pooled.emplace_back(v, true);
  for (const double v : y) pooled.emplace_back(v, false);
  std::sort(pooled.begin(), pooled.end(),
            [](const auto& a, const auto& b) { return a.first < b.first; });
  std::vector<double> rank(n);
  double tie_term = 0;  // sum of t^3 - t over tie groups
  for (std::size_t i = 0; i < n;) {
    std::size_t j = i;
    while (j + 1 < n && pooled[j + 1].first == pooled[i].first) ++j;
    const double mid = 0.5 * static_cast<double>(i + j) + 1;
    for (std::size_t k = i; k <= j; ++k) rank[k] = mid;
    const auto t = static_cast<double>(j - i + 1);
    tie_term += t * t * t - t;
    i = j + 1;
  }
  RankSumResult result;
  for (std::size_t k = 0; k < n; ++k) {
    if (pooled[k].second) result.w_x += rank[k];
  }
  const auto fx = static_cast<double>(nx), fy = static_cast<double>(ny),
             fn = static_cast<double>(n);
  result.u_x = result.w_x - fx * (fx + 1) / 2;
  result.u_y = fx * fy - result.u_x;

  const double mu = fx * fy / 2;
  const double variance = fx * fy / 12 * ((fn + 1) - tie_term / (fn * (fn - 1)));
  if (variance > 0) {
    const double excess = std::max(0.0, std::abs(result.u_x - mu) - 0.5);
    result.z = std::copysign(excess, result.u_x - mu) / std::sqrt(variance);
  }
  const bool exact = method == RankSumMethod::kExact || (method == RankSumMethod::kAuto && n <= 60);
  if (!exact) {
    result.p_value = variance > 0 ? std::min(1.0, 2 * NormalCdf(-std::abs(result.z))) : 1.0;
    return result;
  }
  // The permutation distribution of x's rank sum: every choice of nx of the n mid-ranks is
  // equally likely. Doubled mid-ranks are integers; ways[k][s] counts k-subsets summing to s.
  std::vector<long> doubled(n);
  long total_sum = 0;
  for (std::size_t k = 0; k < n; ++k) {
    doubled[k] = std::lround(2 * rank[k]);
    total_sum += doubled[k];
  }
  const std::size_t width = static_cast<std::size_t>(total_sum) + 1;
  std::vector<long double> ways((nx + 1) * width, 0.0L);
  ways[0] = 1;
  for (std::size_t item = 0; item < n; ++item) {
    const auto r = static_cast<std::size_t>(doubled[item]);
    for (std::size_t k = std::min(nx, item + 1); k >= 1; --k) {
      long double* row = &ways[k * width];
      const long double* below = &ways[(k - 1) * width];
      for (std::size_t s = width - 1; s >= r; --s) {
        row[s] += below[s - r];
        if (s == r) break;
      }
    }
  }
  const auto observed = static_cast<std::size_t>(std::lround(2 * result.w_x));
  long double all = 0, lower = 0, upper = 0;
  const long double* row = &ways[nx * width];
  for (std::size_t s = 0; s < width; ++s) {
    all += row[s];
    if (s <= observed) lower += row[s];
    if (s >= observed) upper += row[s];
  }
  result.exact = true;
  result.p_value = std::min(1.0, static_cast<double>(2 * std::min(lower, upper) / all));
  return result;
}

LillieforsResult LillieforsTest(const std::vector<double>& values, int simulations,
                                std::uint64_t seed) {
  if (values.size() < 4) {
    throw InputError("Lilliefors test: " + std::to_string(values.size()) +
                     " values; it needs at least 4");
  }
  CheckFinite(values, "Lilliefors test:");
  if (std::all_of(values.begin(), values.end(), [&](double v) { return v == values[0]; })) {
    throw InputError("Lilliefors test: all values are equal (zero variance)");
  }
  std::vector<double> sorted = values;
  LillieforsResult result;
  result.d = KolmogorovD(sorted);
  result.p_value = LillieforsPValue(result.d, values.size(), simulations, seed);
  return result;
}

double LillieforsPValue(double d, std::size_t n, int simulations, std::uint64_t seed) {
  if (n < 4 || simulations < 100) {
    throw InputError("Lilliefors p-value: needs n >= 4 and at least 100 simulations");
  }
  // D's null distribution does not depend on the normal's mean and variance: simulate N(0, 1).
  std::mt19937_64 rng(seed);
  std::normal_distribution<double> normal;
  std::vector<double> sample(n);
  int at_least = 0;
  for (int r = 0; r < simulations; ++r) {
    for (double& v : sample) v = normal(rng);
    at_least += KolmogorovD(sample) >= d ? 1 : 0;
  }
  return (at_least + 1.0) / (simulations + 1.0);
}

}  // namespace keepout
