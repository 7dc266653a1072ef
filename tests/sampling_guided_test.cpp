// The guided mixture (common/guiding.glsl): its sampler against the K-lobe pdf, and the EM
// rules (harness/guiding_em.comp) under hostile training data and moving targets.
#include <string>
#include <vector>

#include "sampling_harness.h"

namespace guidegraph::test {
namespace {

// ---- The guided mixture (common/guiding.glsl) ---------------------------------------------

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
// second moment and the outlier clamp, 3 prior and clamp only, 4 rule 2 with the lighting test,
// 5 rule 2 with pi capped at 0.5, 6 rule 2 with k stopping at 8 (harness/guiding_em.comp).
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
  for (uint32_t rule : {1u, 2u, 3u, 4u, 5u}) {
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

// maxWeight caps pi where the second moment would take it higher (the compact target above),
// and every frame stays within the cap (the harness flags a state above it).
TEST_F(GuidedMixture, MaxWeightCapsPi) {
  std::vector<EmResult> results = runEm(device, *shaders, 64, 200, 1, 5);
  for (const EmResult& r : results) {
    EXPECT_EQ(r.flags[0], 0.0f) << "a state left its range";
    EXPECT_LE(r.extra[1], 0.5f * 1.001f);
  }
  EXPECT_GT(summarise(results).pi, 0.45) << "the cap binds: pi sits at it, not below";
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

// maxEpochs (rule 6: k stops at 8) keeps the step at 9^-0.7 = 0.21: 12 frames after the target
// jumped (from x = 0.3 to 0.7) the lobe has moved most of the way, where rule 2 (k about 100,
// step 0.04) has hardly moved (it moves through the posterior's floor only); on a target that
// stays, the fit is still found. k never passes the limit (the harness flags it), also under
// the 10,000 frames of hostile data.
TEST_F(GuidedMixture, MaxEpochsKeepsTheStepAndFollowsAMovedTarget) {
  std::vector<EmResult> moved = runEm(device, *shaders, 64, 112, 6, 6);
  for (const EmResult& r : moved) EXPECT_EQ(r.extra[2], 8.0f);
  LobeSummary limited = summarise(moved);
  LobeSummary unlimited = summarise(runEm(device, *shaders, 64, 112, 6, 2));
  EXPECT_GT(limited.meanX, 0.55);
  EXPECT_LT(unlimited.meanX, 0.4);
  LobeSummary stays = summarise(runEm(device, *shaders, 64, 200, 1, 6));
  EXPECT_NEAR(stays.meanX, 0.3, 0.015);
  EXPECT_NEAR(stays.meanY, 0.6, 0.015);
  for (const EmResult& r : runEm(device, *shaders, 64, 10000, 0, 6)) EXPECT_EQ(r.flags[0], 0.0f);
}

// A batch that holds only its lit samples and says how many it stands for (batchSamples, as a
// world cell's does) trains as the whole batch with its dark samples would: the same mean
// weight (2 lit in 5 once trained: 0.4) and the same lobe.
TEST_F(GuidedMixture, BatchSamplesStandsForTheDarkSamplesLeftOut) {
  LobeSummary litOnly = summarise(runEm(device, *shaders, 64, 200, 7, 2));
  LobeSummary withDark = summarise(runEm(device, *shaders, 64, 200, 8, 2));
  EXPECT_NEAR(withDark.weight, 0.4, 0.02);
  EXPECT_NEAR(litOnly.weight, withDark.weight, 0.02);
  EXPECT_NEAR(litOnly.meanX, 0.3, 0.01);
  EXPECT_NEAR(litOnly.meanY, 0.6, 0.01);
  EXPECT_NEAR(litOnly.pi, withDark.pi, 0.1);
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
