// The BRDF's sampling (passes/common/*.glsl) checked against its own pdf with chi-square tests
// in the manner of Mitsuba's, and its weights, energy and robustness in hard cases.
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <string>
#include <vector>

#include "sampling_harness.h"

namespace guidegraph::test {
namespace {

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

}  // namespace
}  // namespace guidegraph::test
