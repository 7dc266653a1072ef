// `guidegraph test` (docs/testing.md): its statistics against known values, its verdicts on
// synthetic block statistics, the golden file format, and the manifest's named errors.
#include "graph_test_stats.h"

#include <array>
#include <cmath>
#include <fstream>
#include <random>

#include "graph_test.h"
#include "test_common.h"

namespace guidegraph::test {
namespace {

using namespace guidegraph::cli;
using ::testing::HasSubstr;

TEST(GraphTestStats, IncompleteBetaMatchesClosedForms) {
  EXPECT_NEAR(stats::incompleteBeta(2, 3, 0.5), 0.6875, 1e-13);  // binomial sum 11/16
  EXPECT_NEAR(stats::incompleteBeta(1, 1, 0.3), 0.3, 1e-14);
  EXPECT_NEAR(stats::incompleteBeta(3, 1, 0.7), 0.343, 1e-13);  // x^a
  EXPECT_NEAR(stats::incompleteBeta(1, 4, 0.2), 1 - std::pow(0.8, 4), 1e-13);
  EXPECT_NEAR(stats::incompleteBeta(0.5, 0.5, 0.5), 0.5, 1e-13);  // arcsine, symmetric
  // I_x(1/2, 1/2) = (2 / pi) asin(sqrt(x)).
  EXPECT_NEAR(stats::incompleteBeta(0.5, 0.5, 0.1), 2 / M_PI * std::asin(std::sqrt(0.1)), 1e-12);
  EXPECT_NEAR(stats::incompleteBeta(40, 60, 0.4) + stats::incompleteBeta(60, 40, 0.6), 1.0, 1e-12);
  EXPECT_EQ(stats::incompleteBeta(2, 2, 0), 0.0);
  EXPECT_EQ(stats::incompleteBeta(2, 2, 1), 1.0);
  EXPECT_TRUE(std::isnan(stats::incompleteBeta(-1, 2, 0.5)));
}

TEST(GraphTestStats, StudentAndFisherTailsMatchTables) {
  // Two-sided 5% critical values of Student's t.
  EXPECT_NEAR(stats::studentTwoSidedP(12.706204736, 1), 0.05, 1e-8);
  EXPECT_NEAR(stats::studentTwoSidedP(2.228138852, 10), 0.05, 1e-8);
  EXPECT_NEAR(stats::studentTwoSidedP(2.045229642, 29), 0.05, 1e-8);
  EXPECT_NEAR(stats::studentTwoSidedP(3.169272667, 10), 0.01, 1e-8);
  EXPECT_NEAR(stats::studentTwoSidedP(0, 7), 1.0, 1e-14);
  EXPECT_EQ(stats::studentTwoSidedP(INFINITY, 7), 0.0);
  // t with 1 df is Cauchy: P(|T| > 1) = 1/2.
  EXPECT_NEAR(stats::studentTwoSidedP(1, 1), 0.5, 1e-13);
  // Upper 5% and 1% points of F.
  EXPECT_NEAR(stats::fisherUpperP(3.325834530, 5, 10), 0.05, 1e-8);
  EXPECT_NEAR(stats::fisherUpperP(2.403447, 15, 15), 0.05, 1e-6);
  EXPECT_NEAR(stats::fisherUpperP(3.522181, 15, 15), 0.01, 1e-6);
  EXPECT_NEAR(stats::fisherUpperP(1, 9, 9), 0.5, 1e-13);
  EXPECT_EQ(stats::fisherUpperP(0, 3, 4), 1.0);
  EXPECT_NEAR(stats::normalUpperQuantile(0.025), 1.959963984540054, 1e-12);
  EXPECT_NEAR(stats::normalUpperP(1.959963984540054), 0.025, 1e-15);
  EXPECT_NEAR(stats::normalUpperQuantile(0.5), 0.0, 1e-12);
}

TEST(GraphTestStats, MomentsAndWelch) {
  stats::Moments m = stats::moments({1, 2, 3, 4});
  EXPECT_EQ(m.n, 4u);
  EXPECT_DOUBLE_EQ(m.mean, 2.5);
  EXPECT_NEAR(m.variance, 5.0 / 3.0, 1e-15);
  EXPECT_NEAR(m.m4, (2 * 5.0625 + 2 * 0.0625) / 4, 1e-15);
  // Welch: n 10, mean 20, var 4 against n 20, mean 22, var 9.
  stats::Welch w = stats::welch({10, 20, 4, 0}, {20, 22, 9, 0});
  EXPECT_NEAR(w.t, -2.0 / std::sqrt(0.85), 1e-12);
  EXPECT_NEAR(w.df, 0.7225 / (0.16 / 9 + 0.2025 / 19), 1e-9);
  EXPECT_NEAR(w.p, stats::studentTwoSidedP(w.t, w.df), 1e-15);
  EXPECT_GT(w.p, 0.03);
  EXPECT_LT(w.p, 0.045);
  // Equal variances and sizes: df = 2n - 2, the pooled test.
  stats::Welch equal = stats::welch({8, 1, 2, 0}, {8, 0, 2, 0});
  EXPECT_NEAR(equal.df, 14.0, 1e-12);
  // No variance at all: equal means pass, different ones fail.
  EXPECT_EQ(stats::welch({8, 1, 0, 0}, {8, 1, 0, 0}).p, 1.0);
  EXPECT_EQ(stats::welch({8, 1, 0, 0}, {8, 1.5, 0, 0}).p, 0.0);
}

TEST(GraphTestStats, HolmAdjustsStepDown) {
  std::vector<double> adjusted = stats::holmAdjust({0.01, 0.04, 0.03, 0.005});
  EXPECT_NEAR(adjusted[3], 0.02, 1e-15);  // 4 x 0.005
  EXPECT_NEAR(adjusted[0], 0.03, 1e-15);  // 3 x 0.01
  EXPECT_NEAR(adjusted[2], 0.06, 1e-15);  // 2 x 0.03
  EXPECT_NEAR(adjusted[1], 0.06, 1e-15);  // max(1 x 0.04, 0.06): monotone
  EXPECT_EQ(stats::holmAdjust({0.9, 0.8})[0], 1.0);
  EXPECT_TRUE(stats::holmAdjust({}).empty());
}

std::vector<stats::Moments> simulate(std::mt19937& rng, size_t blocks, uint32_t n, double scale,
                                     double shift) {
  std::normal_distribution<double> normal;
  std::vector<stats::Moments> out;
  for (size_t b = 0; b < blocks; ++b) {
    std::vector<double> v;
    for (uint32_t i = 0; i < n; ++i) v.push_back(1.0 + b + shift + scale * normal(rng));
    out.push_back(stats::moments(v));
  }
  return out;
}

TEST(GraphTestStats, FTestAndPooledVarianceRatio) {
  stats::Moments a{16, 0, 2.403447 * 3.0, 0}, b{16, 0, 3.0, 0};
  EXPECT_NEAR(stats::varianceFTestP(a, b, 1.0), 0.05, 1e-6);
  EXPECT_NEAR(stats::varianceFTestP(a, b, 2.403447), 0.5, 1e-6);
  std::mt19937 rng(7);
  // Same variance: the ratio's interval holds 1 and the test passes; twice the standard
  // deviation (4x the variance): it fails.
  auto golden = simulate(rng, 40, 32, 1.0, 0.0);
  auto same = simulate(rng, 40, 16, 1.0, 0.0);
  auto noisier = simulate(rng, 40, 16, 2.0, 0.0);
  stats::PooledRatio r = stats::pooledVarianceRatio(same, golden, 1.0, 0.01);
  EXPECT_LT(r.low, 1.0);
  EXPECT_GT(r.high, 1.0);
  EXPECT_GT(r.p, 0.01);
  EXPECT_EQ(r.blocks, 40u);
  stats::PooledRatio worse = stats::pooledVarianceRatio(noisier, golden, 1.5, 0.01);
  EXPECT_GT(worse.ratio, 3.0);
  EXPECT_LT(worse.ratio, 5.5);
  EXPECT_LT(worse.p, 1e-6);
}

// Unchanged estimators over many simulated runs: Welch + Holm rejects about alpha of the time
// (at most), and a 2% shift in a quarter of the blocks is found.
TEST(GraphTestStats, StatisticalVerdictFalseAlarmsAndPower) {
  std::mt19937 rng(11);
  CheckSpec spec;
  spec.mode = CheckMode::Statistical;
  spec.alpha = 0.05;
  spec.maxVarianceRatio = 1.5;
  int alarms = 0, found = 0;
  const int runs = 200;
  for (int i = 0; i < runs; ++i) {
    BlockStats golden, same, shifted;
    golden.blocksX = same.blocksX = shifted.blocksX = 6;
    golden.blocksY = same.blocksY = shifted.blocksY = 4;
    golden.blocks = simulate(rng, 24, 32, 0.01, 0.0);
    same.blocks = simulate(rng, 24, 16, 0.01, 0.0);
    shifted.blocks = simulate(rng, 24, 16, 0.01, 0.0);
    for (size_t b = 0; b < 6; ++b) shifted.blocks[b].mean *= 1.02;
    CheckResult r1, r2;
    judgeStatistical(spec, same, golden, r1);
    judgeStatistical(spec, shifted, golden, r2);
    alarms += !r1.passed;
    found += !r2.passed;
  }
  EXPECT_LE(alarms, runs * 0.08);
  EXPECT_GE(found, runs * 0.95);
}

TEST(GraphTestGolden, BlockSamplesAndFileRoundTrip) {
  Image image{3, 2, 1, {1, 2, 3, 4, 5, 6}};
  std::vector<double> s = blockSamples(image, 2);
  ASSERT_EQ(s.size(), 2u);
  EXPECT_DOUBLE_EQ(s[0], (1 + 2 + 4 + 5) / 4.0);
  EXPECT_DOUBLE_EQ(s[1], (3 + 6) / 2.0);  // a partial block
  Image rgb{1, 1, 4, {1, 0, 0, 7}};
  EXPECT_NEAR(blockSamples(rgb, 8)[0], 0.2126, 1e-12);

  BlockStats stats = blockStats({{1, 2}, {3, 4}, {5, 9}}, 3, 2, 2);
  EXPECT_EQ(stats.blocksX, 2u);
  EXPECT_DOUBLE_EQ(stats.blocks[1].mean, 5.0);
  auto dir = tempDir("graph-test-golden");
  auto file = dir / "x.blocks";
  writeBlockStats(file, stats);
  BlockStats back = readBlockStats(file);
  ASSERT_EQ(back.blocks.size(), 2u);
  EXPECT_EQ(back.blocks[1].n, 3u);
  EXPECT_DOUBLE_EQ(back.blocks[1].variance, stats.blocks[1].variance);
  EXPECT_DOUBLE_EQ(back.blocks[0].m4, stats.blocks[0].m4);
  std::ofstream(dir / "short.blocks") << "GGBLOCK1";
  EXPECT_THROW(readBlockStats(dir / "short.blocks"), Error);
  std::ofstream(dir / "other.blocks") << std::string(64, 'x');
  try {
    readBlockStats(dir / "other.blocks");
    ADD_FAILURE() << "no error";
  } catch (const Error& e) {
    EXPECT_THAT(e.what(), HasSubstr("other.blocks: expected a guidegraph block-statistics file"));
  }
}

TEST(GraphTestGolden, DeterministicVerdicts) {
  CheckSpec exact;
  CheckResult r;
  r.result = Image{2, 1, 1, {0.5f, 0.25f}};
  r.reference = r.result;
  judgeDeterministic(exact, r);
  EXPECT_TRUE(r.passed);
  r.result.pixels[1] = 0.2500001f;
  judgeDeterministic(exact, r);
  EXPECT_FALSE(r.passed);
  EXPECT_THAT(r.summary, HasSubstr("1 of 2 values differ"));
  CheckSpec tolerance;
  tolerance.mode = CheckMode::Tolerance;
  tolerance.metric = "max_abs";
  tolerance.bound = 1e-6;
  judgeDeterministic(tolerance, r);
  EXPECT_TRUE(r.passed);
  r.result.pixels[0] = 0.6f;
  judgeDeterministic(tolerance, r);
  EXPECT_FALSE(r.passed);
}

class GraphTestManifest : public ::testing::Test {
 protected:
  std::string errorOf(const std::string& json) {
    auto file = dir_ / "m.json";
    std::ofstream(file) << json;
    try {
      loadManifest(file);
    } catch (const Error& e) {
      return e.what();
    }
    return "";
  }
  std::string graph() const { return (sourceDir() / "graphs" / "pattern.json").string(); }
  std::filesystem::path dir_ = tempDir("graph-test-manifest");
};

TEST_F(GraphTestManifest, AcceptsAWholeCaseAndTakesDefaults) {
  auto file = dir_ / "ok.json";
  std::ofstream(file) << R"({"defaults": {"size": "32x18", "seeds": 8, "alpha": 0.01},
    "cases": [{"name": "a", "graph": ")" +
                             graph() + R"(", "frames": 2,
      "checks": [{"output": "tonemap.output", "mode": "exact"},
                 {"output": "accumulate.output", "mode": "statistical", "block": 4,
                  "max_variance_ratio": 2}]}]})";
  Manifest m = loadManifest(file);
  ASSERT_EQ(m.cases.size(), 1u);
  const CaseSpec& c = m.cases[0];
  EXPECT_EQ(c.width, 32u);
  EXPECT_EQ(c.seeds, 8u);
  EXPECT_EQ(c.goldenSeeds, 16u);
  EXPECT_EQ(c.checks[1].block, 4u);
  EXPECT_DOUBLE_EQ(c.checks[1].alpha, 0.01);
  EXPECT_DOUBLE_EQ(c.checks[1].maxVarianceRatio, 2.0);
  EXPECT_EQ(m.goldens, dir_ / "goldens");
}

TEST_F(GraphTestManifest, NamesTheFileAndFieldOfEachMistake) {
  const std::string g = "\"graph\": \"" + graph() + "\"";
  const std::string check = R"("checks": [{"output": "tonemap.output", "mode": "exact"}])";
  EXPECT_THAT(errorOf("[1]"), HasSubstr("m.json: expected a JSON object, got [1]"));
  EXPECT_THAT(errorOf("{"), HasSubstr("m.json: not valid JSON"));
  EXPECT_THAT(errorOf(R"({"cases": []})"),
              HasSubstr("m.json: cases: expected a non-empty array of cases, got []"));
  EXPECT_THAT(errorOf(R"({"casse": []})"), HasSubstr("m.json: casse: unknown field"));
  EXPECT_THAT(errorOf(R"({"cases": [{"name": "a", )" + check + "}]}"),
              HasSubstr("m.json: cases[0].graph: expected a string, got nothing"));
  EXPECT_THAT(errorOf(R"({"cases": [{"name": "a", "graph": "nope.json", )" + check + "}]}"),
              HasSubstr("m.json: cases[0].graph: expected a graph file, got \"nope.json\""));
  EXPECT_THAT(errorOf(R"({"cases": [{"name": "a", "frames": 0, )" + g + ", " + check + "}]}"),
              HasSubstr("m.json: cases[0].frames: expected an integer in [1, 100000], got 0"));
  EXPECT_THAT(errorOf(R"({"cases": [{"name": "a", "size": "big", )" + g + ", " + check + "}]}"),
              HasSubstr("m.json: cases[0].size 'big': expected WxH"));
  EXPECT_THAT(
      errorOf(R"({"defaults": {"seeds": "many"}, "cases": [{"name": "a", )" + g + ", " + check +
              "}]}"),
      HasSubstr("m.json: defaults.seeds: expected an integer in [4, 100000], got \"many\""));
  EXPECT_THAT(errorOf(R"({"cases": [{"name": "a", )" + g +
                      R"(, "checks": [{"output": "tonemap.output", "mode": "fuzzy"}]}]})"),
              HasSubstr("m.json: cases[0].checks[0].mode: expected exact, tolerance or "
                        "statistical, got \"fuzzy\""));
  EXPECT_THAT(errorOf(R"({"cases": [{"name": "a", )" + g +
                      R"(, "checks": [{"output": "tonemap.output", "mode": "tolerance",
                          "metric": "rmse"}]}]})"),
              HasSubstr("m.json: cases[0].checks[0].bound: expected a number >= 0, got nothing"));
  EXPECT_THAT(errorOf(R"({"cases": [{"name": "a", )" + g +
                      R"(, "checks": [{"output": "tonemap", "mode": "exact"}]}]})"),
              HasSubstr("m.json: cases[0].checks[0].output: expected \"pass.port\""));
  EXPECT_THAT(errorOf(R"({"cases": [{"name": "a", )" + g +
                      R"(, "checks": [{"output": "t.o", "mode": "exact", "alpha": 0.1}]}]})"),
              HasSubstr("m.json: cases[0].checks[0].alpha: only for mode statistical"));
  EXPECT_THAT(errorOf(R"({"cases": [{"name": "a", )" + g + ", " + check + R"(}, {"name": "a", )" +
                      g + ", " + check + "}]}"),
              HasSubstr("m.json: cases[1].name: \"a\" names an earlier case too"));
  EXPECT_THAT(errorOf(R"({"cases": [{"name": "a", "params": ["x"], )" + g + ", " + check + "}]}"),
              HasSubstr("m.json: cases[0].params[0]: expected \"pass.name=value\", got \"x\""));
  EXPECT_THAT(errorOf(R"({"cases": [{"name": "a", "animate": true, )" + g + ", " + check + "}]}"),
              HasSubstr("m.json: cases[0].animate: needs a scene"));
}

// docs/schema/test-manifest.schema.json, checked by an independent validator (jsonschema in
// .venv, as tests/json_schema_test.cpp does for graphs): the shipped manifests are valid, and
// manifests the command rejects the schema rejects too.
TEST(GraphTestManifestSchema, ShippedManifestsAreValidAndBrokenOnesAreNot) {
  auto python = sourceDir() / ".venv" / "bin" / "python";
  if (!std::filesystem::exists(python))
    GTEST_FAIL() << "the project's .venv is missing: run scripts/setup-python.sh";
  auto dir = tempDir("graph-test-schema");
  auto validate = [&](const std::filesystem::path& file) {
    std::string command = "'" + python.string() + "' '" +
                          (sourceDir() / "tests" / "validate_json_schema.py").string() + "' '" +
                          (sourceDir() / "docs" / "schema" / "test-manifest.schema.json").string() +
                          "' '" + file.string() + "' > /dev/null 2>&1";
    return std::system(command.c_str());
  };
  EXPECT_EQ(validate(sourceDir() / "tests" / "graphs" / "manifest.json"), 0);
  EXPECT_EQ(validate(sourceDir() / "samples" / "host-embed" / "tests" / "manifest.json"), 0);
  const std::string graph = (sourceDir() / "graphs" / "pattern.json").string();
  for (const std::string& check :
       {R"({"output": "a.b", "mode": "tolerance"})",
        R"({"output": "a.b", "mode": "exact", "alpha": 0.1})",
        R"({"output": "a.b", "mode": "fuzzy"})", R"({"output": "ab", "mode": "exact"})"}) {
    auto file = dir / "broken.json";
    std::ofstream(file) << R"({"cases": [{"name": "a", "graph": ")" + graph + R"(", "checks": [)" +
                               check + "]}]}";
    EXPECT_NE(validate(file), 0) << check;
    EXPECT_THROW(loadManifest(file), Error) << check;
  }
}

TEST(GraphTestManifestFilter, MatchesShellPatterns) {
  EXPECT_TRUE(matchesFilter("pt-*", "pt-cornell"));
  EXPECT_FALSE(matchesFilter("pt", "pt-cornell"));
  EXPECT_TRUE(matchesFilter("pt-cornell", "pt-cornell"));
  EXPECT_TRUE(matchesFilter("*svgf?", "pg_svgf1"));
}

}  // namespace
}  // namespace guidegraph::test
