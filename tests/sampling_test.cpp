// The sampling, BRDF and light-sampling GLSL (passes/common/*.glsl), run on the device through
// compute harnesses (tests/shaders/harness/) and checked against their own pdfs with
// chi-square tests in the manner of Mitsuba's, against round trips and against closed forms.
// Seeds are fixed, so every statistic is the same from run to run.
#include <algorithm>
#include <array>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <limits>
#include <map>
#include <memory>
#include <numbers>
#include <random>
#include <string>
#include <vector>

#include "guidegraph/gpu_scene.h"
#include "guidegraph/sampling_tables.h"
#include "harness.h"
#include "test_common.h"

namespace guidegraph::test {
namespace {

constexpr double kPi = std::numbers::pi;
constexpr double kSignificance = 0.01;
constexpr uint32_t kSamples = 200000;

struct Float4 {
  float x = 0.0f, y = 0.0f, z = 0.0f, w = 0.0f;
};

bool finite(const Float4& v) {
  return std::isfinite(v.x) && std::isfinite(v.y) && std::isfinite(v.z) && std::isfinite(v.w);
}

double length3(const Float4& v) {
  return std::sqrt(double(v.x) * v.x + double(v.y) * v.y + double(v.z) * v.z);
}

// ---- Statistics ---------------------------------------------------------------------------

// Q(a, x) = Gamma(a, x) / Gamma(a): the series for P = 1 - Q below x = a + 1, where it
// converges fast, and the continued fraction for Q (modified Lentz) above.
double regularizedGammaQ(double a, double x) {
  if (!(x > 0.0)) return 1.0;
  const double prefactor = std::exp(a * std::log(x) - x - std::lgamma(a));
  if (x < a + 1.0) {
    double term = 1.0 / a, sum = term;
    for (int n = 1; n < 10000 && term > 1e-17 * sum; ++n) {
      term *= x / (a + n);
      sum += term;
    }
    return std::max(0.0, 1.0 - prefactor * sum);
  }
  constexpr double tiny = 1e-300;
  double b = x + 1.0 - a, c = 1.0 / tiny, d = 1.0 / b, fraction = d;
  for (int i = 1; i < 10000; ++i) {
    const double an = -i * (i - a);
    b += 2.0;
    d = an * d + b;
    if (std::abs(d) < tiny) d = tiny;
    c = b + an / c;
    if (std::abs(c) < tiny) c = tiny;
    d = 1.0 / d;
    const double step = d * c;
    fraction *= step;
    if (std::abs(step - 1.0) < 1e-15) break;
  }
  return prefactor * fraction;
}

double chiSquarePValue(double statistic, int dof) {
  return regularizedGammaQ(0.5 * dof, 0.5 * statistic);
}

struct ChiSquare {
  double statistic = 0.0;
  int dof = 0;
  double pValue = 0.0;
  std::string detail;  // why the test failed outright, or the cells that contribute most
};

std::string describe(const ChiSquare& c) {
  char text[160];
  std::snprintf(text, sizeof text, "chi2 %.1f, %d dof, p %.4f", c.statistic, c.dof, c.pValue);
  return text + (c.detail.empty() ? "" : "; " + c.detail);
}

// What a sample in a cell of zero expectation means: an impossible sample when the
// expectations are exact, or rounding in integrated ones.
enum class ZeroCells { Impossible, Pool };

// Pearson's test of observed against expected counts. Cells expected to hold fewer than 5
// samples are pooled into one, as the chi-square approximation needs.
ChiSquare chiSquareTest(const std::vector<double>& observed, const std::vector<double>& expected,
                        ZeroCells zeroCells = ZeroCells::Impossible) {
  ChiSquare result;
  struct Cell {
    double observed, expected;
    size_t index;
  };
  std::vector<Cell> cells;
  Cell pooled{0.0, 0.0, size_t(-1)};
  for (size_t i = 0; i < observed.size(); ++i) {
    if (zeroCells == ZeroCells::Impossible && expected[i] <= 0.0 && observed[i] > 0.0) {
      result.detail = std::to_string(observed[i]) + " samples in cell " + std::to_string(i) +
                      ", where the pdf is 0";
      return result;
    }
    if (expected[i] < 5.0) {
      pooled.observed += observed[i];
      pooled.expected += expected[i];
    } else {
      cells.push_back({observed[i], expected[i], i});
    }
  }
  if (pooled.expected > 0.0 || pooled.observed > 0.0) {
    if (pooled.expected >= 5.0 || cells.empty()) {
      cells.push_back(pooled);
    } else {
      auto smallest =
          std::min_element(cells.begin(), cells.end(),
                           [](const Cell& a, const Cell& b) { return a.expected < b.expected; });
      smallest->observed += pooled.observed;
      smallest->expected += pooled.expected;
    }
  }
  std::vector<std::pair<double, size_t>> contributions;
  for (const Cell& c : cells) {
    if (c.expected <= 0.0) continue;  // only a pool with nothing to join
    double term = (c.observed - c.expected) * (c.observed - c.expected) / c.expected;
    result.statistic += term;
    contributions.push_back({term, c.index});
  }
  result.dof = int(cells.size()) - 1;
  result.pValue = result.dof > 0 ? chiSquarePValue(result.statistic, result.dof) : 1.0;
  std::sort(contributions.rbegin(), contributions.rend());
  result.detail = "largest terms:";
  for (size_t k = 0; k < std::min<size_t>(4, contributions.size()); ++k) {
    size_t i = contributions[k].second;
    char text[96];
    if (i == size_t(-1)) {
      std::snprintf(text, sizeof text, " pooled %.1f", contributions[k].first);
    } else {
      std::snprintf(text, sizeof text, " cell %zu (%.0f vs %.1f) %.1f", i, observed[i], expected[i],
                    contributions[k].first);
    }
    result.detail += text;
  }
  return result;
}

// ---- The direction harness ----------------------------------------------------------------

enum Distribution : uint32_t { kBrdf = 0, kCosine = 1, kUniform = 2, kGuided = 3 };
enum Chart : uint32_t { kDirectionChart = 0, kStretchedHalfVectorChart = 1 };

struct Material {
  float r = 1.0f, g = 1.0f, b = 1.0f;
  float metallic = 0.0f;
  float roughness = 0.5f;
  float specular = 1.0f;
};

std::string describe(const Material& m) {
  char text[128];
  std::snprintf(text, sizeof text, "base (%g %g %g) metallic %g roughness %g specular %g", m.r, m.g,
                m.b, m.metallic, m.roughness, m.specular);
  return text;
}

// Mirrors the push constants of tests/shaders/harness/directions.glsl.
struct DirectionConstants {
  float baseColorMetallic[4] = {1, 1, 1, 0};
  float woRoughness[4] = {0, 0, 1, 0.5f};
  float specular = 1.0f;
  uint32_t distribution = kBrdf;
  uint32_t chart = kDirectionChart;
  float chartAlpha = 1.0f;
  uint32_t grid[2] = {0, 0};
  uint32_t seed = 1;
  uint32_t pad = 0;
  float lobeMeanWeight[4] = {0.5f, 0.5f, 0.0f, 0.0f};
  float lobeCovariance[4] = {0.01f, 0.0f, 0.01f, 0.0f};
};
static_assert(sizeof(DirectionConstants) == 96);

float ggxAlpha(float roughness) {
  return std::max(roughness * roughness, 1e-3f);
}

// wo at polar angle thetaO (degrees), off the x axis so no symmetry of the frame hides a bug.
DirectionConstants directionConstants(Distribution distribution, const Material& m = {},
                                      double thetaO = 0.0, Chart chart = kDirectionChart,
                                      uint32_t seed = 1) {
  DirectionConstants c;
  c.baseColorMetallic[0] = m.r;
  c.baseColorMetallic[1] = m.g;
  c.baseColorMetallic[2] = m.b;
  c.baseColorMetallic[3] = m.metallic;
  double theta = thetaO * kPi / 180.0, phi = 0.7;
  c.woRoughness[0] = float(std::sin(theta) * std::cos(phi));
  c.woRoughness[1] = float(std::sin(theta) * std::sin(phi));
  c.woRoughness[2] = float(std::cos(theta));
  c.woRoughness[3] = m.roughness;
  c.specular = m.specular;
  c.distribution = distribution;
  c.chart = chart;
  c.chartAlpha = ggxAlpha(m.roughness);
  c.seed = seed;
  return c;
}

struct SampleRecord {
  Float4 wiPdf, weightValid, evalCosPdf, diffuse, specular, chart;
};
static_assert(sizeof(SampleRecord) == 96);

// Histograms over the chart: 10 bins along cos(theta) by 20 along phi, each integrated from
// the GLSL pdf at the centres of a 48 x 48 grid of sub-cells.
constexpr uint32_t kCosThetaBins = 10, kPhiBins = 20, kSubdivision = 48;

// The chart bin of (a, phi), a in [0, 1] and phi in [-pi, pi], on a binsA x binsPhi chart.
uint32_t chartBin(float a, float phi, uint32_t binsA, uint32_t binsPhi) {
  double u = std::clamp(double(a), 0.0, 1.0);
  double v = std::clamp((double(phi) + kPi) / (2.0 * kPi), 0.0, 1.0);
  uint32_t i = std::min(uint32_t(u * binsA), binsA - 1);
  uint32_t j = std::min(uint32_t(v * binsPhi), binsPhi - 1);
  return j * binsA + i;
}

// Expected counts of `samples` draws per chart bin, integrated from a density over the chart
// kSubdivision times finer than the bins (row-major, phi along y); the last entry, what the
// chart leaves out (rejected samples), takes the rest.
std::vector<double> expectedChartCounts(const std::vector<float>& density, uint32_t binsA,
                                        uint32_t binsPhi, uint32_t samples) {
  const uint32_t gridX = binsA * kSubdivision, gridY = binsPhi * kSubdivision;
  const uint32_t bins = binsA * binsPhi;
  std::vector<double> expected(bins + 1, 0.0);
  const double cellMass = double(samples) * (1.0 / gridX) * (2.0 * kPi / gridY);
  for (uint32_t y = 0; y < gridY; ++y) {
    for (uint32_t x = 0; x < gridX; ++x) {
      expected[(y / kSubdivision) * binsA + x / kSubdivision] +=
          double(density[size_t(y) * gridX + x]) * cellMass;
    }
  }
  double charted = 0.0;
  for (uint32_t i = 0; i < bins; ++i) charted += expected[i];
  expected[bins] = std::max(0.0, double(samples) - charted);
  return expected;
}

class DirectionHarness {
 public:
  DirectionHarness(Device& device, ShaderLibrary& shaders, const ShaderDefines& defines = {})
      : device_(device),
        sampler_(device, shaders, "harness/sample_directions.comp", defines),
        density_(device, shaders, "harness/pdf_directions.comp", defines) {}

  std::vector<SampleRecord> sample(DirectionConstants c, uint32_t count) {
    HostBuffer out(device_, uint64_t(count) * sizeof(SampleRecord));
    c.grid[0] = count;
    sampler_.set("samples", out.buffer());
    sampler_.setConstants(c);
    dispatchAndWait(device_, sampler_, count);
    return out.read<SampleRecord>(count);
  }

  std::vector<float> densities(DirectionConstants c, uint32_t gridX, uint32_t gridY) {
    HostBuffer out(device_, uint64_t(gridX) * gridY * sizeof(float));
    c.grid[0] = gridX;
    c.grid[1] = gridY;
    density_.set("densities", out.buffer());
    density_.setConstants(c);
    dispatchAndWait(device_, density_, gridX, gridY);
    return out.read<float>(size_t(gridX) * gridY);
  }

  // Cells: the chart bins, then one for samples the sampler rejected (expected: the mass the
  // pdf leaves out of the hemisphere).
  ChiSquare chiSquare(const DirectionConstants& c, uint32_t samples = kSamples) {
    const uint32_t bins = kCosThetaBins * kPhiBins;
    std::vector<double> observed(bins + 1, 0.0), expected(bins + 1, 0.0);
    std::vector<SampleRecord> records = sample(c, samples);
    for (const SampleRecord& r : records) {
      if (r.chart.z != 0.0f && !(r.evalCosPdf.w > 0.0f)) {
        ChiSquare impossible;
        impossible.detail = "a sample where the pdf is 0";
        return impossible;
      }
      observed[r.chart.z != 0.0f ? binOf(r.chart.x, r.chart.y) : bins] += 1.0;
    }
    std::vector<float> density =
        densities(c, kCosThetaBins * kSubdivision, kPhiBins * kSubdivision);
    expected = expectedChartCounts(density, kCosThetaBins, kPhiBins, samples);
    // A bin whose valid part is a sliver thinner than the integration grid integrates to 0.
    return chiSquareTest(observed, expected, ZeroCells::Pool);
  }

  static uint32_t binOf(float cosTheta, float phi) {
    return chartBin(cosTheta, phi, kCosThetaBins, kPhiBins);
  }

 private:
  Device& device_;
  ComputeProgram sampler_;
  ComputeProgram density_;
};

class HarnessTest : public GraphTest {
 protected:
  DirectionHarness& directions() {
    if (!directions_) directions_ = std::make_unique<DirectionHarness>(device, *shaders);
    return *directions_;
  }

  // Runs a harness that maps each element of the buffer `inputName` to one of `outputName`,
  // with the element count as its only push constant.
  template <typename In, typename Out>
  std::vector<Out> run(const std::string& shader, const std::string& inputName,
                       const std::vector<In>& input, const std::string& outputName) {
    ComputeProgram program(device, *shaders, shader);
    HostBuffer in(device, input.size() * sizeof(In)), out(device, input.size() * sizeof(Out));
    in.write(std::span<const In>(input));
    program.set(inputName, in.buffer());
    program.set(outputName, out.buffer());
    program.setConstants(uint32_t(input.size()));
    dispatchAndWait(device, program, uint32_t(input.size()));
    return out.read<Out>(input.size());
  }

  // The direction harnesses compiled for K guiding lobes (common/guiding.glsl).
  DirectionHarness& directionsWithLobes(uint32_t lobes) {
    auto& h = lobeHarnesses_[lobes];
    if (!h) {
      h = std::make_unique<DirectionHarness>(
          device, *shaders, ShaderDefines{{"GUIDING_LOBES", std::to_string(lobes)}});
    }
    return *h;
  }

  void expectChiSquarePasses(const DirectionConstants& c, const std::string& what,
                             uint32_t lobes = 1) {
    ChiSquare result = (lobes == 1 ? directions() : directionsWithLobes(lobes)).chiSquare(c);
    std::printf("  %s: %s\n", what.c_str(), describe(result).c_str());
    EXPECT_GT(result.pValue, kSignificance) << what << ": " << describe(result);
  }

 private:
  std::unique_ptr<DirectionHarness> directions_;
  std::map<uint32_t, std::unique_ptr<DirectionHarness>> lobeHarnesses_;
};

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

// ---- Chi-square tests of the samplers -----------------------------------------------------

class SamplingChiSquare : public HarnessTest {};

TEST_F(SamplingChiSquare, CosineHemisphere) {
  expectChiSquarePasses(directionConstants(kCosine, {}, 0.0, kDirectionChart, 5), "cosine");
}

struct GgxCase {
  float roughness;
  double thetaO;
};

class BrdfGgxChiSquare : public HarnessTest, public ::testing::WithParamInterface<GgxCase> {};

// A conductor has only the specular lobe, so brdfSample is VNDF sampling plus the reflection.
// The chart is the stretched half vector, where the lobe is smooth at any roughness.
TEST_P(BrdfGgxChiSquare, VisibleNormalSamplingMatchesBrdfPdf) {
  GgxCase p = GetParam();
  Material metal{0.9f, 0.7f, 0.5f, 1.0f, p.roughness, 1.0f};
  uint32_t seed = 100 + uint32_t(p.roughness * 10) * 7 + uint32_t(p.thetaO);
  expectChiSquarePasses(
      directionConstants(kBrdf, metal, p.thetaO, kStretchedHalfVectorChart, seed),
      "roughness " + std::to_string(p.roughness) + " theta_o " + std::to_string(p.thetaO));
}

std::vector<GgxCase> ggxCases() {
  std::vector<GgxCase> cases;
  for (float roughness : {0.1f, 0.3f, 0.7f, 1.0f}) {
    for (double thetaO : {0.0, 45.0, 80.0}) cases.push_back({roughness, thetaO});
  }
  return cases;
}

INSTANTIATE_TEST_SUITE_P(BrdfGgx, BrdfGgxChiSquare, ::testing::ValuesIn(ggxCases()),
                         [](const ::testing::TestParamInfo<GgxCase>& info) {
                           return "roughness" + std::to_string(int(info.param.roughness * 100)) +
                                  "_theta" + std::to_string(int(info.param.thetaO));
                         });

class BrdfSampling : public HarnessTest {};

// The whole one-sample mixture, through brdfSample and brdfPdf.
TEST_F(BrdfSampling, MixtureMatchesBrdfPdf) {
  struct Case {
    Material material;
    double thetaO;
    Chart chart;
  };
  const Case cases[] = {
      {{0.8f, 0.5f, 0.2f, 0.0f, 0.5f, 0.0f}, 30.0, kDirectionChart},  // Lambert only
      {{0.8f, 0.5f, 0.2f, 0.0f, 0.5f, 1.0f}, 45.0, kDirectionChart},  // plastic
      {{0.3f, 0.6f, 0.9f, 0.5f, 0.3f, 0.5f}, 70.0, kDirectionChart},  // half metal
      {{0.9f, 0.6f, 0.3f, 1.0f, 0.4f, 0.0f}, 60.0, kDirectionChart},  // metal, specular unused
      {{1.0f, 1.0f, 1.0f, 0.0f, 0.2f, 1.0f}, 20.0, kStretchedHalfVectorChart},  // glossy plastic
      {{0.0f, 0.0f, 0.0f, 0.0f, 0.6f, 1.0f},
       50.0,
       kDirectionChart},  // black plastic: specular only
  };
  uint32_t seed = 40;
  for (const Case& c : cases) {
    expectChiSquarePasses(directionConstants(kBrdf, c.material, c.thetaO, c.chart, seed++),
                          describe(c.material) + " theta_o " + std::to_string(c.thetaO));
  }
}

// weight == brdfEvalCos / brdfPdf and the returned pdf == brdfPdf(wi), for many materials.
TEST_F(BrdfSampling, WeightIsEvalOverPdfAndPdfMatchesBrdfPdf) {
  const Material materials[] = {
      {0.8f, 0.5f, 0.2f, 0.0f, 0.5f, 1.0f},  {0.8f, 0.5f, 0.2f, 0.0f, 0.5f, 0.0f},
      {0.9f, 0.6f, 0.3f, 1.0f, 0.05f, 1.0f}, {0.3f, 0.6f, 0.9f, 0.4f, 0.8f, 0.7f},
      {1.0f, 1.0f, 1.0f, 0.0f, 0.0f, 1.0f},  {0.0f, 0.0f, 0.0f, 1.0f, 1.0f, 1.0f},
  };
  uint32_t seed = 70;
  for (const Material& m : materials) {
    for (double thetaO : {0.0, 40.0, 85.0}) {
      std::vector<SampleRecord> records =
          directions().sample(directionConstants(kBrdf, m, thetaO, kDirectionChart, seed++), 20000);
      size_t valid = 0;
      for (const SampleRecord& r : records) {
        ASSERT_TRUE(finite(r.wiPdf) && finite(r.weightValid) && finite(r.evalCosPdf));
        if (r.weightValid.w == 0.0f) {
          EXPECT_EQ(r.weightValid.x + r.weightValid.y + r.weightValid.z, 0.0f);
          EXPECT_EQ(r.wiPdf.w, 0.0f);
          continue;
        }
        ++valid;
        const float pdf = r.wiPdf.w, evaluatedPdf = r.evalCosPdf.w;
        ASSERT_GT(pdf, 0.0f);
        EXPECT_NEAR(pdf, evaluatedPdf, 1e-4 * evaluatedPdf) << describe(m);
        const float weight[3] = {r.weightValid.x, r.weightValid.y, r.weightValid.z};
        const float eval[3] = {r.evalCosPdf.x, r.evalCosPdf.y, r.evalCosPdf.z};
        const float split[3] = {r.diffuse.x + r.specular.x, r.diffuse.y + r.specular.y,
                                r.diffuse.z + r.specular.z};
        for (int k = 0; k < 3; ++k) {
          double expectedWeight = double(eval[k]) / double(evaluatedPdf);
          EXPECT_NEAR(weight[k], expectedWeight, 1e-4 * expectedWeight + 1e-12) << describe(m);
          EXPECT_NEAR(split[k], eval[k], 1e-5 * eval[k] + 1e-12) << describe(m);
        }
      }
      EXPECT_GT(valid, records.size() / 4) << describe(m);
    }
  }
}

// ---- Energy -------------------------------------------------------------------------------

class BrdfEnergy : public HarnessTest {
 protected:
  struct Albedo {
    double mean, standardError;
  };
  // The Monte-Carlo albedo, green channel: the mean weight, rejected samples counting 0.
  Albedo albedo(const Material& m, double thetaO, uint32_t seed) {
    std::vector<SampleRecord> records =
        directions().sample(directionConstants(kBrdf, m, thetaO, kDirectionChart, seed), kSamples);
    double sum = 0.0, sum2 = 0.0;
    for (const SampleRecord& r : records) {
      double w = r.weightValid.w != 0.0f ? r.weightValid.y : 0.0;
      sum += w;
      sum2 += w * w;
    }
    double n = double(records.size()), mean = sum / n;
    return {mean, std::sqrt(std::max(0.0, sum2 / n - mean * mean) / n)};
  }
};

TEST_F(BrdfEnergy, WhiteMaterialsReflectAtMostAllLight) {
  uint32_t seed = 200;
  std::printf("  albedo   roughness:");
  const float roughnesses[] = {0.0f, 0.1f, 0.3f, 0.5f, 0.7f, 1.0f};
  for (float r : roughnesses) std::printf(" %6.2f", r);
  std::printf("\n");
  for (double thetaO : {0.0, 45.0, 80.0}) {
    std::printf("  metal   theta_o %2.0f:", thetaO);
    for (float roughness : roughnesses) {
      Material metal{1, 1, 1, 1.0f, roughness, 1.0f};
      Albedo a = albedo(metal, thetaO, seed++);
      std::printf(" %6.4f", a.mean);
      EXPECT_LE(a.mean, 1.0 + 3.0 * a.standardError + 1e-5)
          << describe(metal) << " theta_o " << thetaO;
      EXPECT_GT(a.mean, 0.3);  // GGX at alpha 1 keeps only 1 - ln 2 at normal incidence
    }
    std::printf("\n");
  }
  // The glTF dielectric mixes with Fresnel at wo.h and gains energy at grazing angles (up to
  // ~30% for a white base); at normal incidence it conserves it, which is what is checked.
  for (double thetaO : {0.0, 45.0, 80.0}) {
    std::printf("  plastic theta_o %2.0f:", thetaO);
    for (float roughness : roughnesses) {
      Material plastic{1, 1, 1, 0.0f, roughness, 1.0f};
      Albedo a = albedo(plastic, thetaO, seed++);
      std::printf(" %6.4f", a.mean);
      if (thetaO == 0.0) {
        EXPECT_LE(a.mean, 1.0 + 3.0 * a.standardError + 1e-5) << describe(plastic);
      }
    }
    std::printf("\n");
  }
}

TEST_F(BrdfEnergy, WhiteLambertReflectsAllLight) {
  uint32_t seed = 300;
  for (double thetaO : {0.0, 45.0, 80.0, 89.0}) {
    for (float roughness : {0.0f, 0.5f, 1.0f}) {
      Material lambert{1, 1, 1, 0.0f, roughness, 0.0f};
      Albedo a = albedo(lambert, thetaO, seed++);
      EXPECT_NEAR(a.mean, 1.0, 0.01) << describe(lambert) << " theta_o " << thetaO;
    }
  }
}

// ---- Robustness ---------------------------------------------------------------------------

struct BrdfQuery {
  Float4 baseColorMetallic, roughnessSpecular, wo, wi, u;
};
struct BrdfResult {
  Float4 evalCosPdf, diffuse, specular, sampledWiPdf, sampledWeightOk, visibleNormal;
};

class BrdfRobustness : public HarnessTest {};

TEST_F(BrdfRobustness, NoNanOrInfInHardCases) {
  auto direction = [](double z, double phi) {
    double s = std::sqrt(std::max(0.0, 1.0 - z * z));
    return Float4{float(s * std::cos(phi)), float(s * std::sin(phi)), float(z), 0};
  };
  const Float4 wos[] = {direction(1.0, 0),   direction(1e-6, 0.3), direction(1e-3, 2.0),
                        direction(0.5, 1.0), direction(0.0, 0.5),  direction(-0.3, 0.2)};
  std::vector<Float4> wis = {direction(1.0, 0), direction(0.0, 1.0), direction(1e-6, 3.0),
                             direction(0.7, -2.0), direction(-0.5, 0.0)};
  const float almostOne = 1.0f - 1.0f / 16777216.0f;
  const Float4 us[] = {{0, 0, 0, 0},
                       {almostOne, almostOne, almostOne, 0},
                       {0.5f, 0.5f, 0.5f, 0},
                       {0.0f, almostOne, 0.95f, 0},
                       {0.3f, 0.8f, 0.05f, 0}};
  std::vector<BrdfQuery> queries;
  for (float roughness : {0.0f, 0.01f, 0.5f, 1.0f}) {
    for (float base : {0.0f, 1.0f}) {
      for (float metallic : {0.0f, 0.5f, 1.0f}) {
        for (float specular : {0.0f, 1.0f}) {
          for (const Float4& wo : wos) {
            std::vector<Float4> targets = wis;
            targets.push_back({-wo.x, -wo.y, wo.z, 0});  // the mirror direction
            for (const Float4& wi : targets) {
              for (const Float4& u : us) {
                queries.push_back(
                    {{base, base, base, metallic}, {roughness, specular, 0, 0}, wo, wi, u});
              }
            }
          }
        }
      }
    }
  }
  std::vector<BrdfResult> results =
      run<BrdfQuery, BrdfResult>("harness/eval_brdf.comp", "queries", queries, "results");
  size_t accepted = 0;
  for (size_t i = 0; i < queries.size(); ++i) {
    const BrdfQuery& q = queries[i];
    const BrdfResult& r = results[i];
    std::string where = "query " + std::to_string(i) + ": roughness " +
                        std::to_string(q.roughnessSpecular.x) + " base " +
                        std::to_string(q.baseColorMetallic.x) + " metallic " +
                        std::to_string(q.baseColorMetallic.w) + " specular " +
                        std::to_string(q.roughnessSpecular.y) + " wo.z " + std::to_string(q.wo.z) +
                        " wi.z " + std::to_string(q.wi.z);
    ASSERT_TRUE(finite(r.evalCosPdf) && finite(r.diffuse) && finite(r.specular) &&
                finite(r.sampledWiPdf) && finite(r.sampledWeightOk) && finite(r.visibleNormal))
        << where;
    EXPECT_GE(std::min({r.evalCosPdf.x, r.evalCosPdf.y, r.evalCosPdf.z, r.evalCosPdf.w}), 0.0f)
        << where;
    EXPECT_GE(std::min({r.sampledWeightOk.x, r.sampledWeightOk.y, r.sampledWeightOk.z}), 0.0f)
        << where;
    if (q.wo.z <= 0.0f || q.wi.z <= 0.0f) {
      EXPECT_EQ(r.evalCosPdf.x + r.evalCosPdf.y + r.evalCosPdf.z + r.evalCosPdf.w, 0.0f) << where;
    }
    if (q.wo.z <= 0.0f) {
      EXPECT_EQ(r.sampledWeightOk.w, 0.0f) << where;
      EXPECT_EQ(r.sampledWeightOk.x + r.sampledWeightOk.y + r.sampledWeightOk.z, 0.0f) << where;
    } else {
      EXPECT_NEAR(length3(r.visibleNormal), 1.0, 1e-5) << where;
      EXPECT_GE(r.visibleNormal.z, 0.0f) << where;
    }
    if (r.sampledWeightOk.w != 0.0f) {
      ++accepted;
      EXPECT_GT(r.sampledWiPdf.z, 0.0f) << where;
      EXPECT_GT(r.sampledWiPdf.w, 0.0f) << where;
      EXPECT_NEAR(length3(r.sampledWiPdf), 1.0, 1e-5) << where;
      // Bounded by 2 F / p_specular or base / p_diffuse with p >= 0.1.
      EXPECT_LE(std::max({r.sampledWeightOk.x, r.sampledWeightOk.y, r.sampledWeightOk.z}), 25.0f)
          << where;
    } else {
      EXPECT_EQ(r.sampledWiPdf.w, 0.0f) << where;
    }
  }
  EXPECT_GT(accepted, queries.size() / 4);
}

// ---- Glass: the rough dielectric and the BSDF mixture --------------------------------------

enum GlassDistribution : uint32_t { kDielectric = 0, kBsdf = 1 };
enum GlassChart : uint32_t { kSphereChart = 0, kStretchedHalfVectorsChart = 1 };

// Mirrors the push constants of tests/shaders/harness/glass_directions.glsl.
struct GlassConstants {
  float baseColorMetallic[4] = {1, 1, 1, 0};
  float woEta[4] = {0, 0, 1, 1.5f};
  float roughness = 0.5f;
  float specular = 1.0f;
  float transmission = 1.0f;
  uint32_t distribution = kDielectric;
  uint32_t chart = kStretchedHalfVectorsChart;
  uint32_t seed = 1;
  uint32_t grid[2] = {0, 0};
};
static_assert(sizeof(GlassConstants) == 64);

struct GlassCase {
  float roughness;
  float eta;
  double thetaO;
};

std::string describe(const GlassCase& c) {
  char text[96];
  std::snprintf(text, sizeof text, "roughness %g eta %g theta_o %g", c.roughness, c.eta, c.thetaO);
  return text;
}

// wo at polar angle thetaO (degrees), off the x axis as in directionConstants.
GlassConstants glassConstants(const GlassCase& c, uint32_t seed,
                              GlassDistribution distribution = kDielectric,
                              GlassChart chart = kStretchedHalfVectorsChart) {
  GlassConstants g;
  double theta = c.thetaO * kPi / 180.0, phi = 0.7;
  g.woEta[0] = float(std::sin(theta) * std::cos(phi));
  g.woEta[1] = float(std::sin(theta) * std::sin(phi));
  g.woEta[2] = float(std::cos(theta));
  g.woEta[3] = c.eta;
  g.roughness = c.roughness;
  g.distribution = distribution;
  g.chart = chart;
  g.seed = seed;
  return g;
}

struct GlassRecord {
  Float4 wiPdf, weightValid, evalPdf, chartDelta;
};
static_assert(sizeof(GlassRecord) == 64);

// Histograms over the glass chart: 20 bins along u by 20 along phi, each integrated from the
// GLSL pdf at the centres of a 48 x 48 grid of sub-cells.
constexpr uint32_t kGlassUBins = 20, kGlassPhiBins = 20;

class GlassHarness {
 public:
  GlassHarness(Device& device, ShaderLibrary& shaders)
      : device_(device),
        sampler_(device, shaders, "harness/glass_sample.comp"),
        density_(device, shaders, "harness/glass_pdf.comp") {}

  std::vector<GlassRecord> sample(GlassConstants c, uint32_t count) {
    HostBuffer out(device_, uint64_t(count) * sizeof(GlassRecord));
    c.grid[0] = count;
    sampler_.set("samples", out.buffer());
    sampler_.setConstants(c);
    dispatchAndWait(device_, sampler_, count);
    return out.read<GlassRecord>(count);
  }

  // As DirectionHarness::chiSquare, over the full sphere; delta samples must not occur.
  ChiSquare chiSquare(GlassConstants c, uint32_t samples = kSamples) {
    const uint32_t bins = kGlassUBins * kGlassPhiBins;
    std::vector<double> observed(bins + 1, 0.0), expected(bins + 1, 0.0);
    for (const GlassRecord& r : sample(c, samples)) {
      if (r.chartDelta.w != 0.0f || (r.chartDelta.z != 0.0f && !(r.evalPdf.w > 0.0f))) {
        ChiSquare impossible;
        impossible.detail = "a delta sample, or a sample where the pdf is 0";
        return impossible;
      }
      observed[r.chartDelta.z != 0.0f ? binOf(r.chartDelta.x, r.chartDelta.y) : bins] += 1.0;
    }
    const uint32_t gridX = kGlassUBins * kSubdivision, gridY = kGlassPhiBins * kSubdivision;
    HostBuffer out(device_, uint64_t(gridX) * gridY * sizeof(float));
    c.grid[0] = gridX;
    c.grid[1] = gridY;
    density_.set("densities", out.buffer());
    density_.setConstants(c);
    dispatchAndWait(device_, density_, gridX, gridY);
    std::vector<float> density = out.read<float>(size_t(gridX) * gridY);
    expected = expectedChartCounts(density, kGlassUBins, kGlassPhiBins, samples);
    return chiSquareTest(observed, expected, ZeroCells::Pool);
  }

  static uint32_t binOf(float u, float phi) { return chartBin(u, phi, kGlassUBins, kGlassPhiBins); }

 private:
  Device& device_;
  ComputeProgram sampler_;
  ComputeProgram density_;
};

class GlassTest : public HarnessTest {
 protected:
  GlassHarness& glass() {
    if (!glass_) glass_ = std::make_unique<GlassHarness>(device, *shaders);
    return *glass_;
  }

  void expectGlassChiSquarePasses(const GlassConstants& c, const std::string& what) {
    ChiSquare result = glass().chiSquare(c);
    std::printf("  %s: %s\n", what.c_str(), describe(result).c_str());
    EXPECT_GT(result.pValue, kSignificance) << what << ": " << describe(result);
  }

 private:
  std::unique_ptr<GlassHarness> glass_;
};

class DielectricChiSquare : public GlassTest, public ::testing::WithParamInterface<GlassCase> {};

// Visible-normal sampling, then reflection or refraction by Fresnel, against the pdf, over
// both hemispheres of stretched half vectors (where the lobes are smooth at any roughness).
TEST_P(DielectricChiSquare, SamplingMatchesPdfOverTheSphere) {
  GlassCase c = GetParam();
  uint32_t seed =
      500 + uint32_t(c.roughness * 100) * 13 + uint32_t(c.eta * 10) * 7 + uint32_t(c.thetaO);
  expectGlassChiSquarePasses(glassConstants(c, seed), describe(c));
}

std::vector<GlassCase> dielectricCases() {
  std::vector<GlassCase> cases;
  // Entering glass and leaving it (total internal reflection beyond 42 degrees), water, and
  // an index close to 1, where the transmitted lobe is narrow.
  for (float eta : {1.5f, 1.0f / 1.5f}) {
    for (float roughness : {0.05f, 0.3f, 0.7f, 1.0f}) {
      for (double thetaO : {0.0, 60.0, 89.0}) cases.push_back({roughness, eta, thetaO});
    }
  }
  cases.push_back({0.2f, 1.33f, 30.0});
  cases.push_back({0.5f, 1.05f, 45.0});
  cases.push_back({0.1f, 2.4f, 75.0});
  return cases;
}

INSTANTIATE_TEST_SUITE_P(Glass, DielectricChiSquare, ::testing::ValuesIn(dielectricCases()),
                         [](const ::testing::TestParamInfo<GlassCase>& info) {
                           return "roughness" + std::to_string(int(info.param.roughness * 100)) +
                                  "_eta" + std::to_string(int(info.param.eta * 100)) + "_theta" +
                                  std::to_string(int(info.param.thetaO));
                         });

// The glass blended with the opaque BRDF (KHR_materials_transmission < 1, some metal), over
// directions themselves.
TEST_F(GlassTest, BsdfMixtureSamplingMatchesItsPdf) {
  struct Case {
    float base[3], metallic, transmission;
    GlassCase glass;
  };
  const Case cases[] = {
      {{0.8f, 0.6f, 0.4f}, 0.0f, 0.6f, {0.4f, 1.5f, 30.0}},
      {{0.9f, 0.9f, 0.9f}, 0.3f, 1.0f, {0.5f, 1.0f / 1.5f, 60.0}},
      {{0.2f, 0.7f, 0.3f}, 0.0f, 0.2f, {0.8f, 1.3f, 80.0}},
  };
  uint32_t seed = 900;
  for (const Case& c : cases) {
    GlassConstants g = glassConstants(c.glass, seed++, kBsdf, kSphereChart);
    for (int k = 0; k < 3; ++k) g.baseColorMetallic[k] = c.base[k];
    g.baseColorMetallic[3] = c.metallic;
    g.transmission = c.transmission;
    expectGlassChiSquarePasses(g, describe(c.glass) + " metallic " + std::to_string(c.metallic) +
                                      " transmission " + std::to_string(c.transmission));
  }
}

// weight == value / pdf and the returned pdf == the evaluated one, for rough glass alone and
// for the mixture; smooth glass samples only deltas.
TEST_F(GlassTest, WeightIsValueOverPdfAndPdfMatchesEvaluation) {
  uint32_t seed = 950;
  for (GlassDistribution distribution : {kDielectric, kBsdf}) {
    for (GlassCase c : {GlassCase{0.3f, 1.5f, 40.0}, GlassCase{0.6f, 1.0f / 1.5f, 70.0},
                        GlassCase{0.05f, 1.5f, 85.0}, GlassCase{0.0f, 1.5f, 30.0}}) {
      GlassConstants g = glassConstants(c, seed++, distribution, kSphereChart);
      g.baseColorMetallic[0] = 0.9f;
      g.baseColorMetallic[1] = 0.6f;
      g.baseColorMetallic[2] = 0.3f;
      g.transmission = 0.7f;
      size_t valid = 0, deltas = 0;
      for (const GlassRecord& r : glass().sample(g, 20000)) {
        ASSERT_TRUE(finite(r.wiPdf) && finite(r.weightValid) && finite(r.evalPdf)) << describe(c);
        if (r.weightValid.w == 0.0f) {
          EXPECT_EQ(r.weightValid.x + r.weightValid.y + r.weightValid.z, 0.0f);
          EXPECT_EQ(r.wiPdf.w, 0.0f);
          continue;
        }
        ++valid;
        EXPECT_NEAR(length3(r.wiPdf), 1.0, 1e-5) << describe(c);
        if (r.chartDelta.w != 0.0f) {
          ++deltas;
          EXPECT_GT(r.wiPdf.w, 0.0f);
          EXPECT_LE(r.wiPdf.w, 1.0f + 1e-6f);
          continue;
        }
        const float pdf = r.wiPdf.w, evaluatedPdf = r.evalPdf.w;
        ASSERT_GT(pdf, 0.0f) << describe(c);
        EXPECT_NEAR(pdf, evaluatedPdf, 1e-4 * evaluatedPdf) << describe(c);
        const float weight[3] = {r.weightValid.x, r.weightValid.y, r.weightValid.z};
        const float value[3] = {r.evalPdf.x, r.evalPdf.y, r.evalPdf.z};
        for (int k = 0; k < 3; ++k) {
          double expectedWeight = double(value[k]) / double(evaluatedPdf);
          EXPECT_NEAR(weight[k], expectedWeight, 1e-4 * expectedWeight + 1e-12) << describe(c);
        }
      }
      EXPECT_GT(valid, 10000u) << describe(c);
      if (c.roughness == 0.0f && distribution == kDielectric) {
        EXPECT_EQ(deltas, valid);
      }
      if (c.roughness > 0.05f) {
        EXPECT_EQ(deltas, 0u) << describe(c);
      }
    }
  }
}

// The flux each sample carries: transmission's weight holds radiance's 1 / eta^2, which energy
// conservation does not see.
double fluxWeight(const GlassRecord& r, float eta) {
  if (r.weightValid.w == 0.0f) return 0.0;
  return r.weightValid.y * (r.wiPdf.z < 0.0f ? double(eta) * eta : 1.0);
}

// White glass without absorption reflects and transmits at most all light (single-scattering
// GGX loses some at high roughness) and, smooth, exactly all of it. The table printed is
// R + T per eta and viewing angle.
TEST_F(GlassTest, WhiteGlassConservesEnergy) {
  uint32_t seed = 1000;
  std::printf("  R + T      roughness:     0   0.05    0.3    0.6    1.0\n");
  for (float eta : {1.5f, 1.0f / 1.5f, 1.33f}) {
    for (double thetaO : {0.0, 45.0, 80.0, 89.5}) {
      std::printf("  eta %.3f theta_o %4.1f:", eta, thetaO);
      for (float roughness : {0.0f, 0.05f, 0.3f, 0.6f, 1.0f}) {
        GlassCase c{roughness, eta, thetaO};
        std::vector<GlassRecord> records = glass().sample(glassConstants(c, seed++), kSamples);
        double sum = 0.0, sum2 = 0.0;
        for (const GlassRecord& r : records) {
          double w = fluxWeight(r, eta);
          sum += w;
          sum2 += w * w;
        }
        double n = double(records.size()), mean = sum / n;
        double standardError = std::sqrt(std::max(0.0, sum2 / n - mean * mean) / n);
        std::printf(" %6.4f", mean);
        EXPECT_LE(mean, 1.0 + 3.0 * standardError + 1e-5) << describe(c);
        if (roughness == 0.0f) {
          EXPECT_NEAR(mean, 1.0, 1e-5) << describe(c);
        } else if (roughness <= 0.05f && thetaO < 85.0) {
          EXPECT_GT(mean, 0.999) << describe(c);
        } else {
          // Single scattering loses what would bounce between microfacets: most at alpha 1
          // leaving glass, where much of it is also totally reflected (~0.42 at normal view).
          EXPECT_GT(mean, 0.35) << describe(c);
        }
      }
      std::printf("\n");
    }
  }
}

// Smooth glass: reflection is chosen with probability F(wo.z) and the two deltas go where the
// law of reflection and Snell's law say, with weights 1 and tint / eta^2.
TEST_F(GlassTest, SmoothGlassFollowsFresnelAndSnell) {
  uint32_t seed = 1100;
  for (float eta : {1.5f, 1.0f / 1.5f}) {
    for (double thetaO : {0.0, 30.0, 60.0, 85.0}) {
      GlassCase c{0.0f, eta, thetaO};
      GlassConstants g = glassConstants(c, seed++);
      g.baseColorMetallic[0] = 0.5f;
      double cosO = std::cos(thetaO * kPi / 180.0), sinO = std::sin(thetaO * kPi / 180.0);
      double sinT = sinO / eta;
      double fresnel = 1.0;
      if (sinT < 1.0) {
        double cosT = std::sqrt(1.0 - sinT * sinT);
        double rs = (cosO - eta * cosT) / (cosO + eta * cosT);
        double rp = (eta * cosO - cosT) / (eta * cosO + cosT);
        fresnel = 0.5 * (rs * rs + rp * rp);
      }
      const uint32_t n = 40000;
      size_t reflected = 0;
      for (const GlassRecord& r : glass().sample(g, n)) {
        ASSERT_EQ(r.weightValid.w, 1.0f) << describe(c);
        ASSERT_EQ(r.chartDelta.w, 1.0f) << describe(c);
        if (r.wiPdf.z > 0.0f) {
          ++reflected;
          EXPECT_NEAR(r.wiPdf.z, cosO, 1e-5) << describe(c);
          EXPECT_NEAR(r.wiPdf.x, -g.woEta[0], 1e-5) << describe(c);
          EXPECT_NEAR(r.weightValid.x, 1.0f, 1e-6) << describe(c);
          EXPECT_NEAR(r.wiPdf.w, fresnel, 1e-5) << describe(c);
        } else {
          double sinWi = std::sqrt(double(r.wiPdf.x) * r.wiPdf.x + double(r.wiPdf.y) * r.wiPdf.y);
          EXPECT_NEAR(sinWi, sinT, 1e-5) << describe(c);
          // The refracted direction stays in the plane of incidence, on the far side.
          EXPECT_LT(r.wiPdf.x * g.woEta[0], 1e-7f) << describe(c);
          EXPECT_NEAR(r.weightValid.x, 0.5 / (double(eta) * eta), 1e-5) << describe(c);
          EXPECT_NEAR(r.weightValid.y, 1.0 / (double(eta) * eta), 1e-5) << describe(c);
          EXPECT_NEAR(r.wiPdf.w, 1.0 - fresnel, 1e-5) << describe(c);
        }
      }
      double p = double(reflected) / n;
      EXPECT_NEAR(p, fresnel, 4.0 * std::sqrt(fresnel * (1.0 - fresnel) / n) + 1e-9) << describe(c);
    }
  }
}

struct GlassQuery {
  Float4 baseColorMetallic, roughnessEtaTransmission, wo, wi, u;
};
struct GlassResult {
  Float4 dielectricValuePdf, dielectricSampleWiPdf, dielectricSampleWeightOk, bsdfValuePdf,
      bsdfSampleWiPdf, bsdfSampleWeightOk, fresnelDelta;
};

Float4 unitDirection(double z, double phi) {
  double s = std::sqrt(std::max(0.0, 1.0 - z * z));
  return Float4{float(s * std::cos(phi)), float(s * std::sin(phi)), float(z), 0};
}

// ior 1 (index matched), ior 0 (Fresnel 1), grazing and below-the-surface wo, roughness 0 and
// the delta threshold, and directions at the horizon, through the surface and at the mirror.
TEST_F(GlassTest, NoNanOrInfInHardCases) {
  const Float4 wos[] = {unitDirection(1.0, 0),    unitDirection(1e-6, 0.3),
                        unitDirection(1e-3, 2.0), unitDirection(0.5, 1.0),
                        unitDirection(0.0, 0.5),  unitDirection(-0.3, 0.2)};
  const float almostOne = 1.0f - 1.0f / 16777216.0f;
  const Float4 us[] = {{0, 0, 0, 0},
                       {almostOne, almostOne, almostOne, 0},
                       {0.5f, 0.5f, 0.5f, 0},
                       {0.0f, almostOne, 0.95f, 0},
                       {0.3f, 0.8f, 0.05f, 0}};
  std::vector<GlassQuery> queries;
  for (float roughness : {0.0f, 0.0316f, 0.032f, 0.05f, 0.5f, 1.0f}) {
    for (float eta : {1.5f, 1.0f / 1.5f, 1.0f, 1.00001f, 0.0f, 1e-6f, 1e6f}) {
      for (float transmission : {0.0f, 0.5f, 1.0f}) {
        for (const Float4& wo : wos) {
          std::vector<Float4> targets = {unitDirection(1.0, 0),    unitDirection(0.0, 1.0),
                                         unitDirection(-1.0, 0),   unitDirection(-1e-6, 3.0),
                                         unitDirection(0.7, -2.0), unitDirection(-0.5, 0.0)};
          targets.push_back({-wo.x, -wo.y, wo.z, 0});   // the mirror direction
          targets.push_back({-wo.x, -wo.y, -wo.z, 0});  // straight through
          for (const Float4& wi : targets) {
            for (const Float4& u : us) {
              queries.push_back({{1, 1, 1, 0.0f}, {roughness, eta, transmission, 1.0f}, wo, wi, u});
            }
          }
        }
      }
    }
  }
  std::vector<GlassResult> results =
      run<GlassQuery, GlassResult>("harness/eval_glass.comp", "queries", queries, "results");
  size_t accepted = 0;
  for (size_t i = 0; i < queries.size(); ++i) {
    const GlassQuery& q = queries[i];
    const GlassResult& r = results[i];
    char where[160];
    std::snprintf(where, sizeof where,
                  "query %zu: roughness %g eta %g transmission %g wo.z %g wi.z %g", i,
                  q.roughnessEtaTransmission.x, q.roughnessEtaTransmission.y,
                  q.roughnessEtaTransmission.z, q.wo.z, q.wi.z);
    ASSERT_TRUE(finite(r.dielectricValuePdf) && finite(r.dielectricSampleWiPdf) &&
                finite(r.dielectricSampleWeightOk) && finite(r.bsdfValuePdf) &&
                finite(r.bsdfSampleWiPdf) && finite(r.bsdfSampleWeightOk) && finite(r.fresnelDelta))
        << where;
    for (const Float4* v : {&r.dielectricValuePdf, &r.bsdfValuePdf, &r.dielectricSampleWeightOk,
                            &r.bsdfSampleWeightOk}) {
      EXPECT_GE(std::min({v->x, v->y, v->z, v->w}), 0.0f) << where;
    }
    EXPECT_GE(r.fresnelDelta.x, 0.0f) << where;
    EXPECT_LE(r.fresnelDelta.x, 1.0f) << where;
    if (q.wo.z <= 0.0f) {
      EXPECT_EQ(r.dielectricSampleWeightOk.w + r.bsdfSampleWeightOk.w, 0.0f) << where;
      EXPECT_EQ(r.dielectricValuePdf.w + r.bsdfValuePdf.w, 0.0f) << where;
    }
    for (const Float4* s : {&r.dielectricSampleWiPdf, &r.bsdfSampleWiPdf}) {
      const Float4& ok =
          s == &r.dielectricSampleWiPdf ? r.dielectricSampleWeightOk : r.bsdfSampleWeightOk;
      if (ok.w == 0.0f) {
        EXPECT_EQ(s->w, 0.0f) << where;
        continue;
      }
      ++accepted;
      EXPECT_NEAR(length3(*s), 1.0, 1e-5) << where;
      EXPECT_GT(s->w, 0.0f) << where;
      EXPECT_NE(s->z, 0.0f) << where;
    }
  }
  EXPECT_GT(accepted, queries.size() / 2);
}

// Fresnel: 0.04 at normal incidence into glass, 1 at grazing and under total internal
// reflection, and the same from either side of a refraction. The BSDF's reciprocity: the
// reflection is symmetric, and the transmission obeys eta^2 f(wo, wi; eta) = f(wi, wo; 1/eta)
// with both directions turned to the side they start from.
TEST_F(GlassTest, FresnelAndReciprocity) {
  std::vector<GlassQuery> queries;
  auto fresnelQuery = [&](double cosTheta, float eta) {
    queries.push_back(
        {{1, 1, 1, 0}, {0.5f, eta, 1, 1}, unitDirection(cosTheta, 0.0), unitDirection(1.0, 0), {}});
  };
  fresnelQuery(1.0, 1.5f);
  fresnelQuery(0.0, 1.5f);
  fresnelQuery(std::sqrt(1.0 - 0.7 * 0.7), 1.0f / 1.5f);  // sin 0.7 > 1 / 1.5: total reflection
  // A refraction pair: cos 0.8 into glass, and back out along the refracted angle.
  double sinT = 0.6 / 1.5, cosT = std::sqrt(1.0 - sinT * sinT);
  fresnelQuery(0.8, 1.5f);
  fresnelQuery(cosT, 1.0f / 1.5f);
  const size_t fresnelCount = queries.size();

  // Pairs (wo, wi; eta) and (flip wi, flip wo; 1/eta) for transmission, (wi, wo; eta) for
  // reflection.
  std::mt19937 rng(7);
  std::uniform_real_distribution<double> uniform(0.0, 1.0);
  for (int k = 0; k < 200; ++k) {
    float roughness = float(0.1 + 0.9 * uniform(rng));
    float eta = k % 2 ? 1.5f : 1.0f / 1.33f;
    Float4 wo = unitDirection(0.05 + 0.95 * uniform(rng), 2.0 * kPi * uniform(rng));
    bool transmitted = k % 4 < 2;
    Float4 wi = unitDirection((transmitted ? -1.0 : 1.0) * (0.05 + 0.95 * uniform(rng)),
                              2.0 * kPi * uniform(rng));
    Float4 params{roughness, eta, 1, 1};
    queries.push_back({{1, 1, 1, 0}, params, wo, wi, {}});
    if (transmitted) {
      queries.push_back({{1, 1, 1, 0},
                         {roughness, 1.0f / eta, 1, 1},
                         {wi.x, wi.y, -wi.z, 0},
                         {wo.x, wo.y, -wo.z, 0},
                         {}});
    } else {
      queries.push_back({{1, 1, 1, 0}, params, wi, wo, {}});
    }
  }
  std::vector<GlassResult> results =
      run<GlassQuery, GlassResult>("harness/eval_glass.comp", "queries", queries, "results");
  EXPECT_NEAR(results[0].fresnelDelta.x, 0.04, 1e-6);
  EXPECT_NEAR(results[1].fresnelDelta.x, 1.0, 1e-6);
  EXPECT_EQ(results[2].fresnelDelta.x, 1.0f);
  EXPECT_NEAR(results[3].fresnelDelta.x, results[4].fresnelDelta.x, 1e-5);
  EXPECT_GT(results[3].fresnelDelta.x, 0.04f);
  size_t nonzero = 0;
  for (size_t i = fresnelCount; i < queries.size(); i += 2) {
    const GlassQuery& a = queries[i];
    const GlassQuery& b = queries[i + 1];
    // f = value / |cos theta_i|.
    double fa = results[i].dielectricValuePdf.y / std::abs(double(a.wi.z));
    double fb = results[i + 1].dielectricValuePdf.y / std::abs(double(b.wi.z));
    bool transmitted = a.wi.z < 0.0f;
    double eta = a.roughnessEtaTransmission.y;
    double expected = transmitted ? fa * eta * eta : fa;
    if (fb > 0.0) ++nonzero;
    EXPECT_NEAR(fb, expected, 1e-3 * expected + 1e-6)
        << (transmitted ? "transmission" : "reflection") << " pair " << i << " eta " << eta;
  }
  EXPECT_GT(nonzero, 100u);
}

// ---- Alias tables -------------------------------------------------------------------------

class AliasTable : public HarnessTest {};

// The chance the table gives index i: its own share of bucket i plus what aliases to it.
std::vector<double> aliasProbabilities(const std::vector<AliasEntry>& table) {
  std::vector<double> p(table.size(), 0.0);
  for (size_t i = 0; i < table.size(); ++i) {
    p[i] += table[i].probability / double(table.size());
    p[table[i].alias] += (1.0 - table[i].probability) / double(table.size());
  }
  return p;
}

TEST_F(AliasTable, BuildsTheExactDistribution) {
  std::vector<float> weights = {3.0f, 0.0f, 1.0f, 10.0f, 0.5f, 0.5f, 2.0f, 0.0f, 7.0f, 1e-6f};
  double total = 0.0;
  for (float w : weights) total += w;
  std::vector<AliasEntry> table = buildAliasTable(weights);
  ASSERT_EQ(table.size(), weights.size());
  std::vector<double> p = aliasProbabilities(table);
  for (size_t i = 0; i < weights.size(); ++i) {
    EXPECT_NEAR(p[i], weights[i] / total, 1e-7) << i;
    EXPECT_NEAR(table[i].pdf, weights[i] / total, 1e-7) << i;
    EXPECT_GE(table[i].probability, 0.0f);
    EXPECT_LE(table[i].probability, 1.0f);
    EXPECT_LT(table[i].alias, table.size());
  }
  EXPECT_EQ(table[1].probability, 0.0f) << "a zero weight always hands over to its alias";
}

TEST_F(AliasTable, DegenerateWeightsGiveUniformTables) {
  // No weights at all: one entry of pdf 1, so a sampler always has something to pick.
  std::vector<AliasEntry> none = buildAliasTable({});
  ASSERT_EQ(none.size(), 1u);
  EXPECT_EQ(none[0].pdf, 1.0f);
  const float nan = std::nanf(""), inf = std::numeric_limits<float>::infinity();
  for (std::vector<float> weights :
       {std::vector<float>{0, 0, 0, 0}, std::vector<float>{nan, nan, nan},
        std::vector<float>{-1, 0, -2}, std::vector<float>{inf, nan}}) {
    std::vector<AliasEntry> table = buildAliasTable(weights);
    std::vector<double> p = aliasProbabilities(table);
    for (size_t i = 0; i < weights.size(); ++i) {
      EXPECT_NEAR(p[i], 1.0 / weights.size(), 1e-7);
      EXPECT_FLOAT_EQ(table[i].pdf, 1.0f / weights.size());
    }
  }
  // Unusable weights among usable ones count as zero.
  std::vector<AliasEntry> mixed = buildAliasTable(std::vector<float>{1.0f, nan, -3.0f, 3.0f});
  EXPECT_FLOAT_EQ(mixed[0].pdf, 0.25f);
  EXPECT_EQ(mixed[1].pdf, 0.0f);
  EXPECT_EQ(mixed[2].pdf, 0.0f);
  EXPECT_FLOAT_EQ(mixed[3].pdf, 0.75f);
  std::vector<AliasEntry> single = buildAliasTable(std::vector<float>{5.0f});
  EXPECT_EQ(single[0].probability, 1.0f);
  EXPECT_EQ(single[0].pdf, 1.0f);
}

TEST_F(AliasTable, GlslSamplerMatchesWeights) {
  std::vector<float> weights;
  for (int i = 0; i < 37; ++i) weights.push_back(i % 5 == 0 ? 0.0f : float(1 + (i * 7) % 11));
  weights[13] = 60.0f;
  double total = 0.0;
  for (float w : weights) total += w;
  std::vector<AliasEntry> table = buildAliasTable(weights);
  ComputeProgram program(device, *shaders, "harness/alias_sample.comp");
  HostBuffer tableBuffer(device, table.size() * sizeof(AliasEntry));
  HostBuffer picks(device, kSamples * sizeof(uint32_t));
  tableBuffer.write(std::span<const AliasEntry>(table));
  program.set("table", tableBuffer.buffer());
  program.set("picks", picks.buffer());
  for (uint32_t oneDimensional : {0u, 1u}) {
    struct {
      uint32_t count, samples, seed, oneDimensional;
    } constants{uint32_t(table.size()), kSamples, 17 + oneDimensional, oneDimensional};
    program.setConstants(constants);
    dispatchAndWait(device, program, kSamples);
    std::vector<double> observed(weights.size(), 0.0), expected(weights.size(), 0.0);
    for (uint32_t index : picks.read<uint32_t>(kSamples)) {
      ASSERT_LT(index, weights.size());
      observed[index] += 1.0;
    }
    for (size_t i = 0; i < weights.size(); ++i) expected[i] = kSamples * weights[i] / total;
    ChiSquare result = chiSquareTest(observed, expected);
    std::printf("  %s: %s\n", oneDimensional ? "ALIAS_SAMPLE_1D" : "ALIAS_SAMPLE",
                describe(result).c_str());
    EXPECT_GT(result.pValue, kSignificance) << describe(result);
  }
}

// ---- Environment maps ---------------------------------------------------------------------

class EnvironmentSampling : public HarnessTest {
 protected:
  static constexpr uint32_t kWidth = 16, kHeight = 8;

  // A sky-like map: a bright sun texel, a gradient, a black band and a coloured patch.
  static std::vector<float> syntheticMap() {
    std::vector<float> rgb(kWidth * kHeight * 3);
    for (uint32_t y = 0; y < kHeight; ++y) {
      for (uint32_t x = 0; x < kWidth; ++x) {
        float* t = &rgb[(y * kWidth + x) * 3];
        float sky = 0.2f + 0.1f * float(x) / kWidth + 0.05f * float(kHeight - y);
        t[0] = sky;
        t[1] = sky;
        t[2] = 1.5f * sky;
        if (y == 5) t[0] = t[1] = t[2] = 0.0f;
        if (x >= 10 && x < 13 && y >= 6) t[0] = 3.0f;
      }
    }
    float* sun = &rgb[(2 * kWidth + 4) * 3];
    sun[0] = sun[1] = sun[2] = 40.0f;
    return rgb;
  }
};

TEST_F(EnvironmentSampling, TexelPdfIsLuminanceTimesSinTheta) {
  std::vector<float> rgb = syntheticMap();
  EnvironmentDistribution d = buildEnvironmentDistribution(kWidth, kHeight, rgb);
  EXPECT_EQ(d.width, kWidth);
  EXPECT_EQ(d.height, kHeight);
  ASSERT_EQ(d.table.size(), size_t(kWidth) * kHeight);
  std::vector<double> weight(d.table.size());
  double total = 0.0;
  for (uint32_t y = 0; y < kHeight; ++y) {
    for (uint32_t x = 0; x < kWidth; ++x) {
      const float* t = &rgb[(y * kWidth + x) * 3];
      size_t i = y * kWidth + x;
      weight[i] =
          (0.2126 * t[0] + 0.7152 * t[1] + 0.0722 * t[2]) * std::sin((y + 0.5) * kPi / kHeight);
      total += weight[i];
    }
  }
  for (size_t i = 0; i < weight.size(); ++i) EXPECT_NEAR(d.table[i].pdf, weight[i] / total, 1e-6);
  EXPECT_THROW(buildEnvironmentDistribution(kWidth, kHeight, std::vector<float>(10)), Error);
  EnvironmentDistribution black =
      buildEnvironmentDistribution(4, 2, std::vector<float>(4 * 2 * 3, 0.0f));
  for (const AliasEntry& e : black.table) EXPECT_FLOAT_EQ(e.pdf, 1.0f / 8.0f);
}

TEST_F(EnvironmentSampling, EquirectConventionAndRoundTrip) {
  std::vector<std::array<float, 2>> uvs = {{0.5f, 0.5f}, {0.75f, 0.5f}, {0.25f, 0.5f},
                                           {0.0f, 0.5f}, {0.3f, 0.0f},  {0.3f, 1.0f}};
  std::mt19937 rng(5);
  std::uniform_real_distribution<float> uniform(0.001f, 0.999f);
  for (int i = 0; i < 2000; ++i) uvs.push_back({uniform(rng), uniform(rng)});
  auto results = run<std::array<float, 2>, std::array<Float4, 2>>(
      "harness/environment_mapping.comp", "points", uvs, "results");
  auto expectDirection = [&](size_t i, float x, float y, float z) {
    const Float4& d = results[i][0];
    EXPECT_NEAR(d.x, x, 1e-6) << "uv " << uvs[i][0] << ", " << uvs[i][1];
    EXPECT_NEAR(d.y, y, 1e-6) << "uv " << uvs[i][0] << ", " << uvs[i][1];
    EXPECT_NEAR(d.z, z, 1e-6) << "uv " << uvs[i][0] << ", " << uvs[i][1];
  };
  expectDirection(0, 1, 0, 0);   // u = 0.5 faces +X
  expectDirection(1, 0, 0, 1);   // u = 0.75 faces +Z
  expectDirection(2, 0, 0, -1);  // u = 0.25 faces -Z
  expectDirection(3, -1, 0, 0);  // u = 0 faces -X
  expectDirection(4, 0, 1, 0);   // v = 0, the top row, looks up
  expectDirection(5, 0, -1, 0);
  for (size_t i = 0; i < uvs.size(); ++i) {
    ASSERT_TRUE(finite(results[i][0]) && finite(results[i][1]));
    EXPECT_NEAR(length3(results[i][0]), 1.0, 1e-6);
    if (i < 6) continue;
    EXPECT_NEAR(results[i][1].x, uvs[i][0], 1e-5);
    EXPECT_NEAR(results[i][1].y, uvs[i][1], 1e-5);
  }
}

struct EnvironmentSample {
  Float4 dirPdf, evaluated;
};

// Texels are drawn with the table's pdf, and the direction pdf is that pdf over the texel's
// solid angle (checked against a closed form on the host).
TEST_F(EnvironmentSampling, SamplesFollowTheTablePdf) {
  EnvironmentDistribution d = buildEnvironmentDistribution(kWidth, kHeight, syntheticMap());
  ComputeProgram program(device, *shaders, "harness/environment_sample.comp");
  HostBuffer table(device, d.table.size() * sizeof(AliasEntry));
  HostBuffer out(device, kSamples * sizeof(EnvironmentSample));
  table.write(std::span<const AliasEntry>(d.table));
  program.set("table", table.buffer());
  program.set("samples", out.buffer());
  struct {
    uint32_t size[2], count, seed;
  } constants{{kWidth, kHeight}, kSamples, 23};
  program.setConstants(constants);
  dispatchAndWait(device, program, kSamples);

  std::vector<double> observed(d.table.size(), 0.0), expected(d.table.size(), 0.0);
  size_t mismatchedPdfs = 0;
  for (const EnvironmentSample& s : out.read<EnvironmentSample>(kSamples)) {
    ASSERT_TRUE(finite(s.dirPdf));
    uint32_t texel;
    std::memcpy(&texel, &s.evaluated.y, sizeof texel);
    ASSERT_LT(texel, d.table.size());
    observed[texel] += 1.0;
    double sinTheta = std::hypot(s.dirPdf.x, s.dirPdf.z);
    double pdf = d.table[texel].pdf * kWidth * kHeight / (2.0 * kPi * kPi * sinTheta);
    EXPECT_NEAR(s.dirPdf.w, pdf, 1e-4 * pdf);
    // A sample on a texel edge may round into the neighbour when mapped back.
    if (std::abs(s.evaluated.x - s.dirPdf.w) > 1e-4 * s.dirPdf.w) ++mismatchedPdfs;
  }
  EXPECT_LT(mismatchedPdfs, kSamples / 10000)
      << "ENVIRONMENT_PDF disagrees with ENVIRONMENT_SAMPLE";
  for (size_t i = 0; i < d.table.size(); ++i) expected[i] = kSamples * double(d.table[i].pdf);
  ChiSquare result = chiSquareTest(observed, expected);
  std::printf("  environment texels: %s\n", describe(result).c_str());
  EXPECT_GT(result.pValue, kSignificance) << describe(result);
}

TEST_F(EnvironmentSampling, DirectionPdfIntegratesToOne) {
  EnvironmentDistribution d = buildEnvironmentDistribution(kWidth, kHeight, syntheticMap());
  ComputeProgram program(device, *shaders, "harness/environment_pdf.comp");
  // Not multiples of the map's size, so grid cells straddle texel edges.
  constexpr uint32_t gridX = 1000, gridY = 500;
  HostBuffer table(device, d.table.size() * sizeof(AliasEntry));
  HostBuffer out(device, gridX * gridY * sizeof(float));
  table.write(std::span<const AliasEntry>(d.table));
  program.set("table", table.buffer());
  program.set("densities", out.buffer());
  struct {
    uint32_t size[2], grid[2];
  } constants{{kWidth, kHeight}, {gridX, gridY}};
  program.setConstants(constants);
  dispatchAndWait(device, program, gridX, gridY);
  std::vector<float> pdfs = out.read<float>(gridX * gridY);
  double integral = 0.0;
  for (uint32_t y = 0; y < gridY; ++y) {
    double solidAngle = std::sin(kPi * (y + 0.5) / gridY) * (kPi / gridY) * (2.0 * kPi / gridX);
    for (uint32_t x = 0; x < gridX; ++x) {
      float pdf = pdfs[size_t(y) * gridX + x];
      ASSERT_TRUE(std::isfinite(pdf) && pdf >= 0.0f);
      integral += pdf * solidAngle;
    }
  }
  std::printf("  integral of the environment pdf: %.5f\n", integral);
  EXPECT_NEAR(integral, 1.0, 1e-3);
}

}  // namespace
}  // namespace guidegraph::test

// ---- Light sampling: emissive triangles picked by power, points uniform by area -----------
namespace guidegraph::test {
namespace {

class LightSampling : public HarnessTest {};

Scene twoEmitterScene() {
  Scene s;
  s.sourcePath = "emitters";
  guidegraph::Material dim, bright;
  dim.emissiveFactor = glm::vec3(1.0f);
  bright.emissiveFactor = glm::vec3(4.0f);
  dim.doubleSided = bright.doubleSided = false;
  s.materials = {dim, bright};
  auto add = [&](glm::vec3 a, glm::vec3 b, glm::vec3 c, uint32_t material) {
    uint32_t base = uint32_t(s.vertices.size());
    glm::vec3 n = glm::normalize(glm::cross(b - a, c - a));
    for (glm::vec3 p : {a, b, c}) {
      Vertex v;
      v.position = p;
      v.normal = n;
      s.vertices.push_back(v);
      s.bounds.extend(p);
    }
    s.indices.insert(s.indices.end(), {base, base + 1, base + 2});
    s.triangleMaterials.push_back(material);
  };
  // A dim quad overhead facing down and a bright triangle to the side facing the origin.
  add({-1, 1, -1}, {1, 1, -1}, {1, 1, 1}, 0);
  add({-1, 1, -1}, {1, 1, 1}, {-1, 1, 1}, 0);
  add({2, -0.5f, -0.8f}, {2, 0.8f, 0.8f}, {2, 0.8f, -0.8f}, 1);
  s.emissiveTriangles = findEmissiveTriangles(s);
  return s;
}

TEST_F(LightSampling, EmissiveTrianglesMatchTheirSolidAnglePdf) {
  auto scene = std::make_shared<const Scene>(twoEmitterScene());
  ASSERT_EQ(scene->emissiveTriangles.size(), 3u);
  GpuScene gpu(device, scene);
  ComputeProgram program(device, *shaders, "harness/light_sample.comp", gpu.defines());
  gpu.bind(program);
  constexpr uint32_t samples = 200000, rows = 16, columns = 32, sub = 32;
  const uint32_t queries = rows * columns * sub * sub;
  HostBuffer directionsIn(device, uint64_t(queries) * 16),
      results(device, uint64_t(std::max(samples, queries)) * 16);
  struct {
    float position[4];
    uint32_t count, mode, pad0, pad1;
  } constants{{0.0f, 0.0f, 0.0f, 0.0f}, samples, 0, 0, 0};
  program.set("directions", directionsIn.buffer());
  program.set("results", results.buffer());
  program.setConstants(constants);
  dispatchAndWait(device, program, samples);
  std::vector<Float4> drawn = results.read<Float4>(samples);

  // Bins over (cos theta from +Y, phi): equal solid angle dcos * dphi each.
  auto binOf = [&](const Float4& d) {
    double len = std::sqrt(double(d.x) * d.x + double(d.y) * d.y + double(d.z) * d.z);
    double c = std::clamp(double(d.y) / len, -1.0, 1.0);
    double phi = std::atan2(double(d.z), double(d.x)) + std::numbers::pi;
    uint32_t row = std::min(rows - 1, uint32_t((c + 1.0) * 0.5 * rows));
    uint32_t column = std::min(columns - 1, uint32_t(phi / (2 * std::numbers::pi) * columns));
    return row * columns + column;
  };
  std::vector<double> observed(rows * columns, 0.0), expected(rows * columns, 0.0);
  for (const Float4& d : drawn) {
    ASSERT_GT(d.w, 0.0f) << "every sample of a visible emitter has a positive pdf";
    observed[binOf(d)] += 1.0;
  }
  // Expected counts: the MIS-side pdf integrated over each bin on a sub-grid.
  std::vector<Float4> grid;
  double cellOmega = (2.0 / rows) * (2 * std::numbers::pi / columns) / (sub * sub);
  for (uint32_t r = 0; r < rows * sub; ++r) {
    for (uint32_t c = 0; c < columns * sub; ++c) {
      double cosTheta = -1.0 + (r + 0.5) * 2.0 / (rows * sub);
      double phi = (c + 0.5) * 2 * std::numbers::pi / (columns * sub) - std::numbers::pi;
      double sinTheta = std::sqrt(std::max(0.0, 1.0 - cosTheta * cosTheta));
      grid.push_back({float(sinTheta * std::cos(phi)), float(cosTheta),
                      float(sinTheta * std::sin(phi)), 0.0f});
    }
  }
  directionsIn.write(std::span<const Float4>(grid));
  constants.count = queries;
  constants.mode = 1;
  program.setConstants(constants);
  dispatchAndWait(device, program, queries);
  std::vector<Float4> pdfs = results.read<Float4>(queries);
  double total = 0.0;
  for (const Float4& p : pdfs) {
    expected[binOf(p)] += double(p.w) * cellOmega * samples;
    total += double(p.w) * cellOmega;
  }
  EXPECT_NEAR(total, 1.0, 0.02) << "the solid-angle pdf integrates to one over the emitters";
  ChiSquare result = chiSquareTest(observed, expected, ZeroCells::Pool);
  std::printf("  emissive triangles: %s\n", describe(result).c_str());
  EXPECT_GT(result.pValue, kSignificance) << describe(result);
}

}  // namespace
}  // namespace guidegraph::test

// ---- The guided mixture (common/guiding.glsl) ---------------------------------------------
namespace guidegraph::test {
namespace {

class GuidedMixture : public HarnessTest {};

struct LobeCase {
  const char* name;
  float meanX, meanY, pi, xx, xy, yy;
};

void setLobe(DirectionConstants& c, const LobeCase& l) {
  c.lobeMeanWeight[0] = l.meanX;
  c.lobeMeanWeight[1] = l.meanY;
  c.lobeMeanWeight[2] = l.pi;
  c.lobeCovariance[0] = l.xx;
  c.lobeCovariance[1] = l.xy;
  c.lobeCovariance[2] = l.yy;
}

// The mixture sampler against its pdf: the Gaussian alone and mixed, centred, correlated, at
// the square's edge and corner (grazing lobes, many null samples), degenerate (regularised).
TEST_F(GuidedMixture, SamplingMatchesTheMixturePdf) {
  const LobeCase cases[] = {
      {"centred", 0.5f, 0.5f, 1.0f, 0.01f, 0.0f, 0.01f},
      {"mixed with the BRDF", 0.3f, 0.6f, 0.5f, 0.02f, 0.005f, 0.01f},
      {"correlated", 0.6f, 0.4f, 0.8f, 0.02f, 0.018f, 0.02f},
      {"at the edge", 1.0f, 0.5f, 0.7f, 0.005f, 0.0f, 0.02f},
      {"in a corner", 0.0f, 0.0f, 0.7f, 0.01f, 0.0f, 0.01f},
      {"degenerate, regularised", 0.4f, 0.4f, 0.6f, 1e-4f, 0.0f, 1e-4f},
  };
  Material diffuse;
  diffuse.roughness = 0.6f;
  for (const LobeCase& l : cases) {
    DirectionConstants c = directionConstants(kGuided, diffuse, 30.0);
    setLobe(c, l);
    expectChiSquarePasses(c, std::string("guided mixture, ") + l.name);
  }
}

// K = 2 and 4 lobes (harness/directions.glsl spreads them over the square, some at its edges
// and corners) mixed with the BRDF: the sampler against the K-lobe pdf.
TEST_F(GuidedMixture, KLobeSamplingMatchesTheMixturePdf) {
  Material diffuse;
  diffuse.roughness = 0.6f;
  Material glossy;
  glossy.roughness = 0.15f;
  for (uint32_t lobes : {2u, 4u}) {
    for (const LobeCase& l : {LobeCase{"spread", 0.3f, 0.6f, 0.7f, 0.01f, 0.004f, 0.008f},
                              LobeCase{"one at an edge", 1.0f, 0.4f, 0.9f, 0.01f, 0.0f, 0.01f}}) {
      for (const Material& m : {diffuse, glossy}) {
        DirectionConstants c = directionConstants(kGuided, m, 35.0);
        setLobe(c, l);
        expectChiSquarePasses(c,
                              std::to_string(lobes) + " lobes, " + l.name +
                                  (m.roughness < 0.5f ? ", glossy" : ", diffuse"),
                              lobes);
      }
    }
  }
}

// The mixture where the BRDF is hardest to mix with: a grazing view (85 degrees) over a rough
// conductor, and a glossy dielectric (roughness 0.15, as in Glossy Sponza) whose peaked
// specular lobe the Gaussian must not break. (Below ~0.1 the chart's quadrature cannot resolve
// the GGX peak; the mixture code is the same.)
TEST_F(GuidedMixture, SamplingMatchesThePdfAtGrazingViewAndOnGlossy) {
  Material conductor;
  conductor.metallic = 1.0f;
  conductor.roughness = 0.4f;
  Material glossy;
  glossy.roughness = 0.15f;
  struct Case {
    const char* name;
    Material m;
    double thetaO;
    Chart chart;
  } cases[] = {{"grazing view, rough conductor", conductor, 85.0, kDirectionChart},
               {"glossy dielectric", glossy, 40.0, kDirectionChart}};
  for (const Case& k : cases) {
    DirectionConstants c = directionConstants(kGuided, k.m, k.thetaO, k.chart);
    c.lobeMeanWeight[0] = 0.35f;
    c.lobeMeanWeight[1] = 0.6f;
    c.lobeMeanWeight[2] = 0.5f;
    c.lobeCovariance[0] = 0.01f;
    c.lobeCovariance[1] = 0.002f;
    c.lobeCovariance[2] = 0.01f;
    expectChiSquarePasses(c, std::string("guided mixture, ") + k.name);
  }
}

// All samples in one direction, or on a line: the moments give a singular covariance, which
// the regularisation keeps invertible with a bounded, finite density.
TEST_F(GuidedMixture, DegenerateMomentsGiveARegularisedLobe) {
  struct Query {
    float moments[4];
    float xyWeight[4];
  };
  struct Result {
    float meanWeight[4];
    float covariancePdf[4];
  };
  std::vector<Query> queries = {
      {{0.3f, 0.7f, 0.09f, 0.49f}, {0.21f, 0.5f, 0, 0}},  // a single point
      {{0.5f, 0.5f, 0.5f * 0.5f + 0.04f, 0.25f + 0.04f}, {0.25f + 0.04f, 0.5f, 0, 0}},  // on a line
      {{1.0f, 0.0f, 1.0f, 0.0f}, {0.0f, 2.0f, 0, 0}},   // a corner, pi out of range
      {{0.5f, 0.5f, 0.2f, 0.2f}, {0.25f, 0.3f, 0, 0}},  // variance below zero by rounding
  };
  std::vector<Result> results =
      run<Query, Result>("harness/guiding_lobe.comp", "queries", queries, "results");
  const double maxDensity = 1.0 / (2.0 * kPi * 1e-4 * std::sqrt(1.0 - 0.99 * 0.99));
  for (size_t i = 0; i < results.size(); ++i) {
    const Result& r = results[i];
    double det = double(r.covariancePdf[0]) * r.covariancePdf[2] -
                 double(r.covariancePdf[1]) * r.covariancePdf[1];
    EXPECT_GT(det, 0.0) << "case " << i;
    EXPECT_TRUE(std::isfinite(r.covariancePdf[3])) << "case " << i;
    EXPECT_GT(r.covariancePdf[3], 0.0f) << "case " << i;
    EXPECT_LE(r.covariancePdf[3], maxDensity * 1.001) << "case " << i;
    EXPECT_GE(r.meanWeight[2], 0.0f);
    EXPECT_LE(r.meanWeight[2], 1.0f);
  }
}

struct EmResult {
  float moments[4];
  float extra[4];
  float flags[4];
};

// rule: 0 the paper's blend, 1 stepwise EM, 2 stepwise with prior, chi-square fit, pi by the
// second moment and the outlier clamp (harness/guiding_em.comp).
std::vector<EmResult> runEm(Device& device, ShaderLibrary& shaders, uint32_t threads,
                            uint32_t frames, uint32_t mode, uint32_t rule = 0) {
  ComputeProgram program(device, shaders, "harness/guiding_em.comp");
  HostBuffer out(device, uint64_t(threads) * sizeof(EmResult));
  program.set("results", out.buffer());
  struct {
    uint32_t threads, frames, mode, rule;
  } constants{threads, frames, mode, rule};
  program.setConstants(constants);
  dispatchAndWait(device, program, threads);
  return out.read<EmResult>(threads);
}

// 10,000 frames of hostile training data: NaN and Inf weights and pdfs, 1e30 and 1e-30
// weights, zero weights, points outside the square and at its corners, frames with nothing
// usable and frames all in one direction. Nothing non-finite may ever reach the state, and
// pi and k stay in range every frame.
TEST_F(GuidedMixture, EmStaysFiniteAndInRangeOver10000Frames) {
  std::vector<EmResult> results = runEm(device, *shaders, 64, 10000, 0);
  for (size_t i = 0; i < results.size(); ++i) {
    EXPECT_EQ(results[i].flags[0], 0.0f)
        << "thread " << i << " saw a non-finite or out-of-range state";
    EXPECT_EQ(results[i].extra[2], 10.0f) << "k reaches kMax";
  }
}

// Samples of a known Gaussian with a uniform BRDF: EM's lobe finds its mean and variances.
TEST_F(GuidedMixture, EmRecoversAKnownGaussian) {
  std::vector<EmResult> results = runEm(device, *shaders, 64, 200, 1);
  double meanX = 0, meanY = 0, varX = 0, varY = 0;
  for (const EmResult& r : results) {
    meanX += r.moments[0];
    meanY += r.moments[1];
    varX += r.moments[2] - r.moments[0] * r.moments[0];
    varY += r.moments[3] - r.moments[1] * r.moments[1];
  }
  double n = double(results.size());
  EXPECT_NEAR(meanX / n, 0.3, 0.01);
  EXPECT_NEAR(meanY / n, 0.6, 0.01);
  EXPECT_NEAR(varX / n, 0.01, 0.002);
  EXPECT_NEAR(varY / n, 0.004, 0.001);
}

struct LobeSummary {
  double meanX = 0, meanY = 0, varX = 0, varY = 0, pi = 0, weight = 0;
};

LobeSummary summarise(const std::vector<EmResult>& results) {
  LobeSummary s;
  for (const EmResult& r : results) {
    s.meanX += r.moments[0];
    s.meanY += r.moments[1];
    s.varX += r.moments[2] - r.moments[0] * r.moments[0];
    s.varY += r.moments[3] - r.moments[1] * r.moments[1];
    s.pi += r.extra[1];
    s.weight += r.extra[3];
  }
  double n = double(results.size());
  s.meanX /= n, s.meanY /= n, s.varX /= n, s.varY /= n, s.pi /= n, s.weight /= n;
  return s;
}

// The stepwise rules under the same hostile data: finite, pi in range, k counting on.
TEST_F(GuidedMixture, StepwiseEmStaysFiniteAndInRangeOver10000Frames) {
  for (uint32_t rule : {1u, 2u, 3u, 4u}) {
    std::vector<EmResult> results = runEm(device, *shaders, 64, 10000, 0, rule);
    for (size_t i = 0; i < results.size(); ++i) {
      EXPECT_EQ(results[i].flags[0], 0.0f)
          << "rule " << rule << " thread " << i << " saw a non-finite or out-of-range state";
      // (Rule 4's lighting test restarts on data with no structure: k need not count on.)
      if (rule != 4u) {
        EXPECT_GT(results[i].extra[2], 10.0f) << "the stepwise rule does not stop at kMax";
      }
    }
  }
}

TEST_F(GuidedMixture, StepwiseEmRecoversAKnownGaussian) {
  for (uint32_t rule : {1u, 2u}) {
    LobeSummary s = summarise(runEm(device, *shaders, 64, 200, 1, rule));
    EXPECT_NEAR(s.meanX, 0.3, 0.01) << "rule " << rule;
    EXPECT_NEAR(s.meanY, 0.6, 0.01) << "rule " << rule;
    // The prior (rule 2: weight 0.1 of variance 0.01) widens the narrow axis a little.
    EXPECT_NEAR(s.varX, 0.01, 0.002) << "rule " << rule;
    EXPECT_NEAR(s.varY, rule == 2 ? 0.0045 : 0.004, 0.001) << "rule " << rule;
    EXPECT_NEAR(s.weight, 1.0, 0.05) << "the mean weight estimates the integral";
  }
}

// A compact target the lobe can hold: pi chosen by the second moment goes high; a target as
// broad as the BRDF: it goes to the floor, where likelihood EM keeps a sizeable share.
TEST_F(GuidedMixture, SecondMomentWeightFollowsWhatTheLobeCanWin) {
  LobeSummary compact = summarise(runEm(device, *shaders, 64, 200, 1, 2));
  EXPECT_GT(compact.pi, 0.6);
  LobeSummary broad = summarise(runEm(device, *shaders, 64, 200, 5, 2));
  EXPECT_LT(broad.pi, 0.1);
}

// One 1e6 sample far from the light every 37th frame: capped at 20 mean weights it cannot
// throw the lobe (rule 3: stepwise, prior and cap); uncapped, the stepwise rule is thrown
// further. (The paper's rule ignores it outright: its posterior has no floor, which is also why
// a lobe that lost its light never comes back, see the degenerate-lobe test.)
TEST_F(GuidedMixture, SingleHugeSamplesDoNotThrowTheLobe) {
  LobeSummary robust = summarise(runEm(device, *shaders, 64, 200, 2, 3));
  EXPECT_NEAR(robust.meanX, 0.3, 0.01);
  EXPECT_NEAR(robust.meanY, 0.6, 0.01);
  EXPECT_LT(robust.varX, 0.013);
  LobeSummary uncapped = summarise(runEm(device, *shaders, 64, 200, 2, 1));
  double robustError = std::hypot(robust.meanX - 0.3, robust.meanY - 0.6);
  double uncappedError = std::hypot(uncapped.meanX - 0.3, uncapped.meanY - 0.6);
  EXPECT_LT(robustError, uncappedError);
}

// The lighting-change test (rule 4): a target that jumps after 100 frames is found again
// within 6 frames, where the same rule without the test (2) has moved less than halfway; on a
// target that stays, the test leaves the fit as good as without it (no false restarts that
// cost accuracy).
TEST_F(GuidedMixture, StepwiseLightingTestFollowsAMovedTarget) {
  LobeSummary with = summarise(runEm(device, *shaders, 64, 106, 6, 4));
  LobeSummary without = summarise(runEm(device, *shaders, 64, 106, 6, 2));
  EXPECT_NEAR(with.meanX, 0.7, 0.03);
  EXPECT_NEAR(with.meanY, 0.3, 0.03);
  EXPECT_LT(without.meanX, 0.5) << "without the test the lobe would have moved this fast too";
  LobeSummary stays = summarise(runEm(device, *shaders, 64, 200, 1, 4));
  EXPECT_NEAR(stays.meanX, 0.3, 0.01);
  EXPECT_NEAR(stays.meanY, 0.6, 0.01);
  EXPECT_NEAR(stays.varX, 0.01, 0.002);
}

// All-zero batches after training: the lobe keeps its shape, the mean weight decays to 0.
TEST_F(GuidedMixture, StepwiseAllZeroBatchesKeepTheLobe) {
  for (uint32_t rule : {1u, 2u}) {
    std::vector<EmResult> results = runEm(device, *shaders, 64, 400, 3, rule);
    LobeSummary s = summarise(results);
    EXPECT_NEAR(s.meanX, 0.3, 0.02) << "rule " << rule;
    EXPECT_NEAR(s.meanY, 0.6, 0.02) << "rule " << rule;
    EXPECT_LT(s.weight, 0.2) << "rule " << rule;
    for (const EmResult& r : results) EXPECT_EQ(r.flags[0], 0.0f);
  }
}

// Every sample on one point, at a corner, on an edge, then the centre, 100 frames each: the
// lobe follows (the posterior's floor lets a lobe that lost its light move) and stays finite;
// with the prior its variance stays well above the regularisation floor. Without the prior a
// collapsed lobe moves more slowly (the step is 0.025 by then): at least halfway.
TEST_F(GuidedMixture, StepwiseDegenerateLobesAtCornersAndEdges) {
  for (uint32_t rule : {1u, 2u, 3u}) {
    std::vector<EmResult> results = runEm(device, *shaders, 8, 300, 4, rule);
    double tolerance = rule == 1 ? 0.25 : 0.1;
    for (const EmResult& r : results) {
      EXPECT_EQ(r.flags[0], 0.0f) << "rule " << rule;
      EXPECT_NEAR(r.moments[0], 0.5, tolerance) << "rule " << rule;
      EXPECT_NEAR(r.moments[1], 0.5, tolerance) << "rule " << rule;
      double varX = r.moments[2] - r.moments[0] * r.moments[0];
      EXPECT_GE(varX, -1e-5) << "rule " << rule;
      if (rule >= 2) {
        EXPECT_GT(varX, 5e-4) << "the prior keeps the lobe from collapsing";
      }
    }
  }
}

}  // namespace
}  // namespace guidegraph::test
