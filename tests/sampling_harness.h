// What the sampling tests (sampling_*_test.cpp) share: Pearson's chi-square test, the
// direction harness (tests/shaders/harness/directions.glsl) with its chart binning, and the
// HarnessTest fixture that runs compute harnesses. Seeds are fixed, so every statistic is the
// same from run to run.
#pragma once

#include <cmath>
#include <cstdint>
#include <map>
#include <memory>
#include <numbers>
#include <span>
#include <string>
#include <vector>

#include "harness.h"
#include "test_common.h"

namespace guidegraph::test {

inline constexpr double kPi = std::numbers::pi;
inline constexpr double kSignificance = 0.01;
inline constexpr uint32_t kSamples = 200000;

struct Float4 {
  float x = 0.0f, y = 0.0f, z = 0.0f, w = 0.0f;
};

inline bool finite(const Float4& v) {
  return std::isfinite(v.x) && std::isfinite(v.y) && std::isfinite(v.z) && std::isfinite(v.w);
}

inline double length3(const Float4& v) {
  return std::sqrt(double(v.x) * v.x + double(v.y) * v.y + double(v.z) * v.z);
}

// ---- Statistics ---------------------------------------------------------------------------

// Q(a, x) = Gamma(a, x) / Gamma(a).
double regularizedGammaQ(double a, double x);
double chiSquarePValue(double statistic, int dof);

struct ChiSquare {
  double statistic = 0.0;
  int dof = 0;
  double pValue = 0.0;
  std::string detail;  // why the test failed outright, or the cells that contribute most
};

std::string describe(const ChiSquare& c);

// What a sample in a cell of zero expectation means: an impossible sample when the
// expectations are exact, or rounding in integrated ones.
enum class ZeroCells { Impossible, Pool };

// Pearson's test of observed against expected counts. Cells expected to hold fewer than 5
// samples are pooled into one, as the chi-square approximation needs.
ChiSquare chiSquareTest(const std::vector<double>& observed, const std::vector<double>& expected,
                        ZeroCells zeroCells = ZeroCells::Impossible);

// ---- The direction harness ----------------------------------------------------------------

enum Distribution : uint32_t { kBrdf = 0, kCosine = 1, kUniform = 2, kGuided = 3 };
enum Chart : uint32_t { kDirectionChart = 0, kStretchedHalfVectorChart = 1 };

struct Material {
  float r = 1.0f, g = 1.0f, b = 1.0f;
  float metallic = 0.0f;
  float roughness = 0.5f;
  float specular = 1.0f;
};

std::string describe(const Material& m);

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

float ggxAlpha(float roughness);

// wo at polar angle thetaO (degrees), off the x axis so no symmetry of the frame hides a bug.
DirectionConstants directionConstants(Distribution distribution, const Material& m = {},
                                      double thetaO = 0.0, Chart chart = kDirectionChart,
                                      uint32_t seed = 1);

struct SampleRecord {
  Float4 wiPdf, weightValid, evalCosPdf, diffuse, specular, chart;
};
static_assert(sizeof(SampleRecord) == 96);

// Histograms over the chart: 10 bins along cos(theta) by 20 along phi, each integrated from
// the GLSL pdf at the centres of a 48 x 48 grid of sub-cells.
inline constexpr uint32_t kCosThetaBins = 10, kPhiBins = 20, kSubdivision = 48;

// The chart bin of (a, phi), a in [0, 1] and phi in [-pi, pi], on a binsA x binsPhi chart.
uint32_t chartBin(float a, float phi, uint32_t binsA, uint32_t binsPhi);

// Expected counts of `samples` draws per chart bin, integrated from a density over the chart
// kSubdivision times finer than the bins (row-major, phi along y); the last entry, what the
// chart leaves out (rejected samples), takes the rest.
std::vector<double> expectedChartCounts(const std::vector<float>& density, uint32_t binsA,
                                        uint32_t binsPhi, uint32_t samples);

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

}  // namespace guidegraph::test
