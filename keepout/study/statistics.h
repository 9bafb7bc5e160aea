#pragma once

#include <cstddef>
#include <cstdint>
#include <vector>

namespace keepout {

/// Thesis §4.2 compares the two modalities with the Wilcoxon rank-sum test and checks normality
/// with the Lilliefors test. Both are here, two-sided, for small samples (ten participants).

enum class RankSumMethod {
  kAuto,    ///< exact for n_x + n_y <= 60, the normal approximation beyond
  kExact,   ///< the permutation distribution of the rank sum (ties kept as mid-ranks)
  kNormal,  ///< normal approximation with tie correction and continuity correction
};

struct RankSumResult {
  double u_x = 0;      ///< Mann-Whitney U of x: pairs (x_i, y_j) with x_i > y_j, ties 1/2
  double u_y = 0;      ///< n_x n_y - u_x
  double w_x = 0;      ///< Wilcoxon's rank sum of x (mid-ranks for ties)
  double z = 0;        ///< the normal approximation's statistic (with continuity correction)
  double p_value = 1;  ///< two-sided
  bool exact = false;  ///< p from the exact distribution
};

/// Wilcoxon rank-sum (Mann-Whitney U) test of x against y.
/// The exact p is twice the smaller tail of the rank sum's permutation distribution (counted by
/// dynamic programming over the mid-ranks, so ties are exact too), capped at 1.
/// @throws InputError if either sample is empty or holds a non-finite value.
RankSumResult RankSumTest(const std::vector<double>& x, const std::vector<double>& y,
                          RankSumMethod method = RankSumMethod::kAuto);

struct LillieforsResult {
  double d = 0;        ///< sup |F_n(x) - Phi((x - mean) / s)|, s the sample standard deviation
  double p_value = 1;  ///< of D under normality with estimated mean and variance
};

/// Lilliefors' test of normality (Kolmogorov-Smirnov with the mean and variance estimated).
/// The p-value comes from the statistic's null distribution, simulated with `simulations`
/// normal samples of the same size (a fixed seed: the same data give the same p).
/// @throws InputError for fewer than 4 values, a non-finite value, or zero variance.
LillieforsResult LillieforsTest(const std::vector<double>& values, int simulations = 100000,
                                std::uint64_t seed = 1);

/// P(D >= d) for Lilliefors' statistic of n normal values, by the same simulation.
double LillieforsPValue(double d, std::size_t n, int simulations = 100000, std::uint64_t seed = 1);

/// The standard normal distribution function.
double NormalCdf(double z);

}  // namespace keepout
