// The efficiency figure's maths (samples/cli/efficiency.h): what bench-quality's equal-time
// verdicts rest on.
#include "efficiency.h"

#include <gtest/gtest.h>

#include <cmath>

namespace guidegraph::test {
namespace {

using namespace guidegraph::cli;

// Half the error at 1.25x the time: 1.6x the work done per unit of time.
TEST(Efficiency, IsErrorTimesTimeOfTheBaselineOverThis) {
  EXPECT_DOUBLE_EQ(efficiencyOver(2.0, 1.0, 1.25), 1.6);
  EXPECT_DOUBLE_EQ(efficiencyOver(1.0, 1.0, 1.0), 1.0);
  EXPECT_DOUBLE_EQ(efficiencyOver(1.0, 2.0, 0.5), 1.0);  // twice the error in half the time
  EXPECT_TRUE(std::isnan(efficiencyOver(1.0, 0.0, 1.0)));
  EXPECT_TRUE(std::isnan(efficiencyOver(1.0, 1.0, 0.0)));
}

// Frames timed back to back: a slow phase of the machine that hits both twins cancels.
TEST(Efficiency, TimeRatioIsTheMedianOfFrameRatios) {
  std::vector<double> guided{12, 24, 13, 60}, unguided{10, 20, 10, 50};
  EXPECT_DOUBLE_EQ(medianRatio(guided, unguided), 1.2);  // ratios 1.2, 1.2, 1.3, 1.2
  EXPECT_DOUBLE_EQ(medianRatio({3, 5}, {1, 1}), 4.0);
  EXPECT_DOUBLE_EQ(medianRatio({1, 2, 3}, {1, 0, 1}), 2.0);  // a zero time is skipped
  EXPECT_TRUE(std::isnan(medianRatio({}, {})));
}

TEST(Efficiency, IntervalIsStudentsOverTheSeeds) {
  EXPECT_DOUBLE_EQ(studentT95(1), 12.706);
  EXPECT_DOUBLE_EQ(studentT95(2), 4.303);
  EXPECT_DOUBLE_EQ(studentT95(30), 2.042);
  EXPECT_DOUBLE_EQ(studentT95(200), 1.96);
  // 1, 2, 3: mean 2, standard error 1 / sqrt(3), t(2) = 4.303.
  MeanInterval m = meanInterval95({1.0, 2.0, 3.0});
  EXPECT_EQ(m.n, 3u);
  EXPECT_DOUBLE_EQ(m.mean, 2.0);
  EXPECT_NEAR(m.high - m.mean, 4.303 / std::sqrt(3.0), 1e-12);
  EXPECT_NEAR(m.mean - m.low, 4.303 / std::sqrt(3.0), 1e-12);
  MeanInterval one = meanInterval95({1.5});
  EXPECT_EQ(one.low, 1.5);
  EXPECT_EQ(one.high, 1.5);
  EXPECT_TRUE(std::isnan(meanInterval95({}).mean));
}

TEST(Efficiency, VerdictNeedsTheWholeIntervalOnOneSide) {
  EXPECT_EQ(equalTimeVerdict(meanInterval95({1.2, 1.3, 1.25})), "pays at equal time");
  EXPECT_EQ(equalTimeVerdict(meanInterval95({0.8, 0.7, 0.75})), "loses at equal time");
  EXPECT_EQ(equalTimeVerdict(meanInterval95({0.9, 1.3, 1.1})), "even within noise");
  EXPECT_EQ(equalTimeVerdict(meanInterval95({1.1})), "pays at equal time (one run)");
  EXPECT_EQ(equalTimeVerdict(meanInterval95({})), "not measured");
}

}  // namespace
}  // namespace guidegraph::test
