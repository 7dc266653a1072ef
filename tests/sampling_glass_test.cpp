// The rough dielectric and the BSDF mixture (passes/common/dielectric.glsl): sampling against
// the pdf over the sphere, weights, energy, Fresnel and Snell, reciprocity and hard cases.
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <memory>
#include <random>
#include <string>
#include <vector>

#include "sampling_harness.h"

namespace guidegraph::test {
namespace {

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

}  // namespace
}  // namespace guidegraph::test
