// Efficiency at equal time, the figure a guide is judged by: 1 / (error x time), as in pbrt
// and in Rath et al. 2022 (EARS). Small pure functions, tested in tests/efficiency_test.cpp.
#pragma once

#include <cstddef>
#include <string>
#include <vector>

namespace guidegraph::cli {

// Efficiency of a configuration over a baseline: (relMSE_baseline x ms_baseline) / (relMSE x
// ms). timeRatio is ms / ms_baseline (timed interleaved, medianRatio). Above 1: less error in
// the same time.
double efficiencyOver(double baselineRelMse, double relMse, double timeRatio);

// The median of a[i] / b[i]: the time ratio of frames timed back to back, which a change of
// the machine's load between frames moves far less than a ratio of two medians.
double medianRatio(const std::vector<double>& a, const std::vector<double>& b);

double mean(const std::vector<double>& values);

// Student's t quantile for a two-sided 95% interval with `dof` degrees of freedom.
double studentT95(size_t dof);

// The mean and its two-sided 95% interval (Student's t over the values); a single value
// gives an interval of zero width (and says so: n == 1).
struct MeanInterval {
  double mean = 0, low = 0, high = 0;
  size_t n = 0;
};
MeanInterval meanInterval95(const std::vector<double>& values);

// "pays at equal time" when the whole interval is above 1, "loses at equal time" when it is
// below, otherwise "even within noise"; with one run, by the mean alone ("(one run)").
std::string equalTimeVerdict(const MeanInterval& efficiency);

}  // namespace guidegraph::cli
