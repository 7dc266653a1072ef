// The warps, frames and MIS heuristics of passes/common/*.glsl through compute harnesses
// (tests/shaders/harness/): round trips, domains, uniformity and closed forms.
#include <algorithm>
#include <array>
#include <cmath>
#include <cstdio>
#include <limits>
#include <random>
#include <vector>

#include "sampling_harness.h"

namespace guidegraph::test {
namespace {

// ---- Warps and frames ---------------------------------------------------------------------

struct MappingResult {
  Float4 disk, hemisphere, square, cosine, triangle;
};

class Mapping : public HarnessTest {
 protected:
  std::vector<MappingResult> map(const std::vector<std::array<float, 2>>& points) {
    return run<std::array<float, 2>, MappingResult>("harness/mapping.comp", "points", points,
                                                    "results");
  }
};

// A 33 x 33 lattice with the centre, corners and edges, plus random points.
std::vector<std::array<float, 2>> squarePoints() {
  std::vector<std::array<float, 2>> points;
  for (int y = 0; y <= 32; ++y) {
    for (int x = 0; x <= 32; ++x) points.push_back({x / 32.0f, y / 32.0f});
  }
  std::mt19937 rng(7);
  std::uniform_real_distribution<float> uniform(0.0f, 1.0f);
  for (int i = 0; i < 4000; ++i) points.push_back({uniform(rng), uniform(rng)});
  // Just off the centre and the diagonals, where the wedges meet.
  for (float e : {1e-6f, 1e-4f, -1e-6f, -1e-4f}) {
    points.push_back({0.5f + e, 0.5f});
    points.push_back({0.5f, 0.5f + e});
    points.push_back({0.75f + e, 0.75f});
    points.push_back({0.25f, 0.75f + e});
  }
  return points;
}

TEST_F(Mapping, ConcentricDiskRoundTripsIncludingCentreCornersAndEdges) {
  std::vector<std::array<float, 2>> points = squarePoints();
  std::vector<MappingResult> results = map(points);
  for (size_t i = 0; i < points.size(); ++i) {
    const auto& u = points[i];
    const MappingResult& r = results[i];
    ASSERT_TRUE(finite(r.disk)) << u[0] << ", " << u[1];
    double radius = std::hypot(r.disk.x, r.disk.y);
    EXPECT_LE(radius, 1.0 + 1e-6);
    // The square's boundary is the unit circle; the centre is the disk's centre.
    double ring = std::max(std::abs(2.0 * u[0] - 1.0), std::abs(2.0 * u[1] - 1.0));
    EXPECT_NEAR(radius, ring, 1e-5) << u[0] << ", " << u[1];
    EXPECT_NEAR(r.disk.z, u[0], 1e-5) << u[0] << ", " << u[1];
    EXPECT_NEAR(r.disk.w, u[1], 1e-5) << u[0] << ", " << u[1];
  }
  EXPECT_EQ(results[16 * 33 + 16].disk.x, 0.0f);  // (0.5, 0.5) exactly
  EXPECT_EQ(results[16 * 33 + 16].disk.z, 0.5f);
}

TEST_F(Mapping, EqualAreaHemisphereRoundTripsAndCoversTheHemisphere) {
  std::vector<std::array<float, 2>> points = squarePoints();
  std::vector<MappingResult> results = map(points);
  for (size_t i = 0; i < points.size(); ++i) {
    const auto& u = points[i];
    const MappingResult& r = results[i];
    ASSERT_TRUE(finite(r.hemisphere) && finite(r.square)) << u[0] << ", " << u[1];
    EXPECT_NEAR(length3(r.hemisphere), 1.0, 2e-6);
    EXPECT_GE(r.hemisphere.z, 0.0f);
    EXPECT_NEAR(r.square.x, u[0], 2e-5) << u[0] << ", " << u[1];
    EXPECT_NEAR(r.square.y, u[1], 2e-5) << u[0] << ", " << u[1];
    bool onEdge = u[0] == 0.0f || u[0] == 1.0f || u[1] == 0.0f || u[1] == 1.0f;
    if (onEdge) {
      EXPECT_NEAR(r.hemisphere.z, 0.0, 1e-6);  // the square's edge is the horizon
    }
  }
  EXPECT_EQ(results[16 * 33 + 16].hemisphere.z, 1.0f);  // the centre is the pole
}

TEST_F(Mapping, CosineHemisphereAndTriangleStayInTheirDomains) {
  std::vector<std::array<float, 2>> points = squarePoints();
  std::vector<MappingResult> results = map(points);
  for (size_t i = 0; i < points.size(); ++i) {
    const MappingResult& r = results[i];
    ASSERT_TRUE(finite(r.cosine) && finite(r.triangle));
    EXPECT_NEAR(length3(r.cosine), 1.0, 2e-6);
    EXPECT_GE(r.cosine.z, 0.0f);
    EXPECT_NEAR(r.cosine.w, r.cosine.z / kPi, 1e-7);
    EXPECT_GE(r.triangle.x, 0.0f);
    EXPECT_GE(r.triangle.y, 0.0f);
    EXPECT_LE(r.triangle.x + r.triangle.y, 1.0f + 1e-6f);
  }
}

// The Jacobian of the lift: uniform square samples must be uniform over the hemisphere
// (pdf 1 / (2 pi)), so each (cos theta, phi) bin holds the same share, known exactly.
TEST_F(Mapping, EqualAreaLiftOfUniformSamplesIsUniform) {
  DirectionConstants c = directionConstants(kUniform);
  std::vector<double> observed(kCosThetaBins * kPhiBins, 0.0);
  std::vector<double> expected(observed.size(), double(kSamples) / double(observed.size()));
  for (const SampleRecord& r : directions().sample(c, kSamples)) {
    ASSERT_EQ(r.chart.z, 1.0f);
    observed[DirectionHarness::binOf(r.chart.x, r.chart.y)] += 1.0;
  }
  ChiSquare result = chiSquareTest(observed, expected);
  std::printf("  uniform hemisphere: %s\n", describe(result).c_str());
  EXPECT_GT(result.pValue, kSignificance) << describe(result);
}

TEST_F(Mapping, TriangleSamplesAreUniform) {
  std::mt19937 rng(11);
  std::uniform_real_distribution<float> uniform(0.0f, 1.0f);
  std::vector<std::array<float, 2>> points(kSamples);
  for (auto& p : points) p = {uniform(rng), uniform(rng)};
  std::vector<MappingResult> results = map(points);
  // An 8 x 8 grid over (b1, b2): cells below the diagonal are whole, those it cuts are halves.
  constexpr int n = 8;
  std::vector<double> observed(n * n, 0.0), expected(n * n, 0.0);
  for (int j = 0; j < n; ++j) {
    for (int i = 0; i < n; ++i) {
      double share = i + j < n - 1 ? 1.0 : (i + j == n - 1 ? 0.5 : 0.0);
      expected[j * n + i] = kSamples * share / (n * n * 0.5);
    }
  }
  for (const MappingResult& r : results) {
    int i = std::min(int(r.triangle.x * n), n - 1), j = std::min(int(r.triangle.y * n), n - 1);
    observed[j * n + i] += 1.0;
  }
  ChiSquare result = chiSquareTest(observed, expected);
  std::printf("  uniform triangle: %s\n", describe(result).c_str());
  EXPECT_GT(result.pValue, kSignificance) << describe(result);
}

struct FrameQuery {
  Float4 n, probe;
};
struct FrameResult {
  Float4 t, b, local, roundTrip;
};

TEST_F(Mapping, OrthonormalBasisIsRightHandedOrthonormalAndDeterministic) {
  std::vector<FrameQuery> queries;
  auto add = [&](double x, double y, double z) {
    double l = std::sqrt(x * x + y * y + z * z);
    queries.push_back({{float(x / l), float(y / l), float(z / l), 0}, {0.3f, -0.5f, 0.8f, 0}});
  };
  add(0, 0, 1);
  add(0, 0, -1);
  add(1, 0, 0);
  add(0, -1, 0);
  add(1e-4, 0, -1);  // near the pole where the formula switches sign
  add(0, 1e-7, -1);
  add(1, 1, 1e-8);
  std::mt19937 rng(3);
  std::normal_distribution<double> normal;
  for (int i = 0; i < 500; ++i) add(normal(rng), normal(rng), normal(rng));
  queries.push_back(queries[10]);  // the same normal twice
  const float inf = std::numeric_limits<float>::infinity();
  queries.push_back({{inf, 0, 0, 0}, {}});
  queries.push_back({{std::nanf(""), 0, 1, 0}, {}});
  std::vector<FrameResult> results =
      run<FrameQuery, FrameResult>("harness/frame.comp", "queries", queries, "results");
  const size_t regular = queries.size() - 2;
  for (size_t i = 0; i < regular; ++i) {
    const Float4 &n = queries[i].n, &t = results[i].t, &b = results[i].b;
    auto dot = [](const Float4& a, const Float4& c) {
      return double(a.x) * c.x + double(a.y) * c.y + double(a.z) * c.z;
    };
    EXPECT_NEAR(length3(t), 1.0, 1e-5) << i;
    EXPECT_NEAR(length3(b), 1.0, 1e-5) << i;
    EXPECT_NEAR(dot(t, b), 0.0, 1e-5) << i;
    EXPECT_NEAR(dot(t, n), 0.0, 1e-5) << i;
    EXPECT_NEAR(dot(b, n), 0.0, 1e-5) << i;
    Float4 cross{t.y * b.z - t.z * b.y, t.z * b.x - t.x * b.z, t.x * b.y - t.y * b.x, 0};
    EXPECT_NEAR(dot(cross, n), 1.0, 1e-5) << i;  // right-handed: t x b = n
    const Float4 &p = queries[i].probe, &back = results[i].roundTrip;
    EXPECT_NEAR(back.x, p.x, 1e-5);
    EXPECT_NEAR(back.y, p.y, 1e-5);
    EXPECT_NEAR(back.z, p.z, 1e-5);
    EXPECT_NEAR(results[i].local.z, dot(p, n), 1e-5);
    EXPECT_EQ(back.w, 1.0f) << "isFiniteVec of a unit normal";
  }
  const FrameResult &twice = results[regular - 1], &once = results[10];
  EXPECT_TRUE(twice.t.x == once.t.x && twice.t.y == once.t.y && twice.t.z == once.t.z &&
              twice.b.x == once.b.x && twice.b.y == once.b.y && twice.b.z == once.b.z);
  EXPECT_EQ(results[regular].roundTrip.w, 0.0f) << "isFiniteVec(inf)";
  EXPECT_EQ(results[regular + 1].roundTrip.w, 0.0f) << "isFiniteVec(nan)";
}

// ---- MIS heuristics -----------------------------------------------------------------------

class SamplingHeuristics : public HarnessTest {};

TEST_F(SamplingHeuristics, FiniteAndInUnitIntervalForZeroInfAndNan) {
  const float inf = std::numeric_limits<float>::infinity(), nan = std::nanf("");
  const float big = 1e30f, tiny = 1e-30f, max = std::numeric_limits<float>::max();
  std::vector<std::array<float, 2>> pairs = {
      {1, 1},   {1, 3},     {3, 1},       {0, 1},   {1, 0},     {0, 0},    {inf, 1},
      {1, inf}, {inf, inf}, {inf, 0},     {0, inf}, {nan, 1},   {1, nan},  {nan, nan},
      {-1, 1},  {big, big}, {tiny, tiny}, {max, 1}, {max, max}, {tiny, 1}, {1e-45f, 1e-45f}};
  std::vector<std::array<float, 2>> weights = run<std::array<float, 2>, std::array<float, 2>>(
      "harness/heuristics.comp", "pairs", pairs, "weights");
  for (size_t i = 0; i < pairs.size(); ++i) {
    for (int k = 0; k < 2; ++k) {
      float w = weights[i][k];
      EXPECT_TRUE(std::isfinite(w) && w >= 0.0f && w <= 1.0f)
          << (k ? "balance" : "power") << "(" << pairs[i][0] << ", " << pairs[i][1] << ") = " << w;
    }
  }
  auto power = [&](size_t i) { return weights[i][0]; };
  auto balance = [&](size_t i) { return weights[i][1]; };
  EXPECT_FLOAT_EQ(power(0), 0.5f);
  EXPECT_FLOAT_EQ(power(1), 0.1f);
  EXPECT_FLOAT_EQ(balance(1), 0.25f);
  EXPECT_FLOAT_EQ(power(2), 0.9f);
  EXPECT_EQ(power(3), 0.0f);  // a strategy that cannot make the sample
  EXPECT_EQ(power(4), 1.0f);
  EXPECT_EQ(power(5), 0.0f);
  EXPECT_EQ(power(6), 1.0f);  // a delta lobe against a finite pdf
  EXPECT_EQ(power(7), 0.0f);
  EXPECT_EQ(power(8), 0.5f);
  EXPECT_EQ(balance(8), 0.5f);
  EXPECT_FLOAT_EQ(power(15), 0.5f);  // would overflow squared
  EXPECT_FLOAT_EQ(power(16), 0.5f);  // would underflow squared
  EXPECT_FLOAT_EQ(balance(18), 0.5f);
}

}  // namespace
}  // namespace guidegraph::test
