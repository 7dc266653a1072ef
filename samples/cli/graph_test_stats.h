// The statistics behind `guidegraph test` (docs/testing.md): small pure functions, each tested
// against known values in tests/graph_test_stats_test.cpp.
#pragma once

#include <cstddef>
#include <cstdint>
#include <vector>

namespace guidegraph::cli::stats {

// Regularized incomplete beta function I_x(a, b) for a, b > 0 and x in [0, 1] (a continued
// fraction, evaluated on the side of (a + 1) / (a + b + 2) where it converges fast).
double incompleteBeta(double a, double b, double x);

// Two-sided p-value of Student's t statistic with `df` degrees of freedom (df > 0, real).
double studentTwoSidedP(double t, double df);
// Upper tail P(F >= f) of Fisher's F distribution with (d1, d2) degrees of freedom.
double fisherUpperP(double f, double d1, double d2);
// Standard normal upper tail P(Z >= z), and its inverse (the z with that upper tail, p in (0,1)).
double normalUpperP(double z);
double normalUpperQuantile(double p);

// A sample summarized: its size, mean, unbiased variance and 4th central moment (biased, 1/n).
struct Moments {
  uint32_t n = 0;
  double mean = 0, variance = 0, m4 = 0;
};
Moments moments(const std::vector<double>& values);

// Welch's unequal-variance t-test of two means. `p` is two-sided; both variances zero gives
// p = 1 for equal means and p = 0 otherwise.
struct Welch {
  double t = 0, df = 0, p = 1;
};
Welch welch(const Moments& a, const Moments& b);

// Holm's step-down correction: the adjusted p-values (min(1, max over the steps so far of
// (m - k) p_(k))), in the input's order. A hypothesis is rejected at level alpha exactly when
// its adjusted p-value is <= alpha.
std::vector<double> holmAdjust(const std::vector<double>& p);

// One-sided F-test of H0: var(test) <= ratio * var(golden), p = P(F >= s_t^2 / (ratio s_g^2)).
double varianceFTestP(const Moments& test, const Moments& golden, double ratio);

// The variance ratio var(test) / var(golden) pooled over blocks: the mean of the per-block log
// ratios, each with its delta-method bias removed, and its standard error from the pooled excess
// kurtosis (so heavy-tailed Monte Carlo estimates do not inflate the verdict). Blocks where
// either variance is 0 are skipped. `p`: one-sided p-value of H0: ratio <= `bound`.
struct PooledRatio {
  double ratio = 1, low = 1, high = 1;  // estimate and its two-sided (1 - alpha) interval
  double p = 1;
  double kurtosis = 0;  // pooled excess kurtosis used (>= 0)
  size_t blocks = 0;
};
PooledRatio pooledVarianceRatio(const std::vector<Moments>& test,
                                const std::vector<Moments>& golden, double bound, double alpha);

}  // namespace guidegraph::cli::stats
