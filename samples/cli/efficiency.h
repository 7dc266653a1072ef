// Efficiency at equal time, the figure a guide is judged by: 1 / (error x time), as in pbrt
// and in Rath et al. 2022 (EARS). Small pure functions, tested in tests/efficiency_test.cpp.
#pragma once

#include <cstddef>
#include <cstdint>
#include <filesystem>
#include <ostream>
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

// A configuration's efficiency over its baseline on one scene, over the seeds' runs.
struct Efficiency {
  std::string scene, config, baseline;
  MeanInterval efficiency, relMseGain, timeRatio;  // relMseGain: baseline's relMSE / this
};

// "1.23 [1.10, 1.36]", or "1.23" from one run.
std::string formatInterval(const MeanInterval& m);

// bench-quality's writers: a scene's efficiency table (relMSE the mean of `frames` frames,
// over `seeds` seeds), the report's first section in words, and the CSV of every figure.
void writeEfficiencyTable(std::ostream& md, uint32_t frames, uint32_t seeds,
                          const std::vector<Efficiency>& rows);
void writeEqualTimeSummary(std::ostream& md, const std::string& deviceName,
                           const std::vector<Efficiency>& rows);
void writeEfficiencyCsv(const std::filesystem::path& file, const std::vector<Efficiency>& rows);

}  // namespace guidegraph::cli
