// The statistics the sampling tests rest on (sampling_harness.h): chi-square p-values against
// tables, and Pearson's test pooling small cells and rejecting impossible samples.
#include <cmath>

#include "sampling_harness.h"

namespace guidegraph::test {
namespace {

// ---- Statistics themselves ----------------------------------------------------------------

class SamplingStatistics : public ::testing::Test {};

TEST_F(SamplingStatistics, ChiSquarePValueMatchesTables) {
  EXPECT_NEAR(chiSquarePValue(3.841459, 1), 0.05, 1e-5);
  EXPECT_NEAR(chiSquarePValue(2.0 * std::log(100.0), 2), 0.01, 1e-9);  // Q = exp(-x / 2)
  EXPECT_NEAR(chiSquarePValue(23.209251, 10), 0.01, 1e-5);
  EXPECT_NEAR(chiSquarePValue(9.341818, 10), 0.5, 1e-5);
  EXPECT_NEAR(chiSquarePValue(135.806723, 100), 0.01, 1e-5);
  EXPECT_NEAR(chiSquarePValue(0.0, 5), 1.0, 1e-12);
}

TEST_F(SamplingStatistics, ChiSquareTestPoolsSmallCellsAndRejectsImpossibleSamples) {
  ChiSquare exact = chiSquareTest({100, 100, 3, 3, 2, 0}, {100, 100, 2, 2, 2, 2});
  EXPECT_EQ(exact.dof, 2);  // the four small cells pooled into one
  EXPECT_NEAR(exact.statistic, 0.0, 1e-12);
  ChiSquare tooSmallToStand = chiSquareTest({100, 100, 1, 2}, {100, 100, 1.5, 1.5});
  EXPECT_EQ(tooSmallToStand.dof, 1);  // the pool joins the smallest regular cell
  ChiSquare impossible = chiSquareTest({100, 1}, {101, 0});
  EXPECT_EQ(impossible.pValue, 0.0);
  ChiSquare skewed = chiSquareTest({1200, 800}, {1000, 1000});
  EXPECT_LT(skewed.pValue, 1e-10);
}

}  // namespace
}  // namespace guidegraph::test
