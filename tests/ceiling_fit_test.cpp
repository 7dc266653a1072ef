// The fits behind `guidegraph bench-ceiling` (samples/cli/ceiling_fit.h) on synthetic pixels,
// and the command itself on a tiny Cornell box.
#include "ceiling_fit.h"

#include <array>
#include <cmath>
#include <fstream>
#include <random>
#include <regex>
#include <sstream>

#include "commands.h"
#include "guidegraph/device.h"
#include "guidegraph/gpu_scene.h"
#include "guidegraph/resource.h"
#include "test_common.h"

namespace guidegraph::test {
namespace {

using namespace cli::ceiling;
using ::testing::HasSubstr;

// The solid-angle density of a Lambertian BRDF at a point of the equal-area square:
// z = 1 - r^2 with r the concentric disk radius max(|2u - 1|, |2v - 1|).
double lambertPdf(double u, double v) {
  double r = std::max(std::abs(2.0 * u - 1.0), std::abs(2.0 * v - 1.0));
  return std::max(1.0 - r * r, 0.0) / kPi;
}

double blob(double u, double v, double cu, double cv, double sigma) {
  double d2 = (u - cu) * (u - cu) + (v - cv) * (v - cv);
  return std::exp(-0.5 * d2 / (sigma * sigma));
}

// `count` uniform samples of f(u, v) with the BRDF pdf b(u, v).
template <typename F, typename B>
std::vector<Sample> probe(int count, F f, B b, uint32_t seed = 7) {
  std::mt19937 rng(seed);
  std::uniform_real_distribution<float> uniform(0.0f, 1.0f);
  std::vector<Sample> samples;
  for (int i = 0; i < count; ++i) {
    float u = uniform(rng), v = uniform(rng);
    samples.push_back({u, v, float(f(u, v)), float(b(u, v))});
  }
  return samples;
}

double uniformBrdf(double, double) {
  return kUniformPdf;
}

// V_brdf / V_model of one pixel.
double ratio(const PixelResult& r, size_t model) {
  return r.variance[0] / std::max(r.variance[model], 1e-300);
}

size_t index(const std::string& name) {
  auto names = ceilingModelNames();
  return size_t(std::find(names.begin(), names.end(), name) - names.begin());
}

void expectFinite(const PixelResult& r) {
  EXPECT_TRUE(std::isfinite(r.integral));
  for (double v : r.variance) {
    EXPECT_TRUE(std::isfinite(v));
    EXPECT_GE(v, 0.0);
  }
}

TEST(CeilingFit, OneBlobIsCapturedByOneLobe) {
  auto samples = probe(
      2048, [](double u, double v) { return 3.0 * blob(u, v, 0.3, 0.6, 0.07); }, uniformBrdf);
  PixelResult r = evaluatePixel(samples, {});
  ASSERT_TRUE(r.valid);
  expectFinite(r);
  double em = ratio(r, index("lobe1-em")), var = ratio(r, index("lobe1-var")),
         hist = ratio(r, index("hist8"));
  EXPECT_GT(em, 5.0) << "a Gaussian target is what one lobe describes";
  EXPECT_GT(var, 0.9 * em) << "the variance fit starts from EM and keeps the better";
  EXPECT_GT(em, 0.7 * hist) << "one lobe is as good as the non-parametric reference here";
  // The fit itself: the lobe sits on the blob with about its size.
  Model fit = fitEm(samples, 1);
  ASSERT_EQ(fit.lobes.size(), 1u);
  EXPECT_NEAR(fit.lobes[0].meanX, 0.3, 0.02);
  EXPECT_NEAR(fit.lobes[0].meanY, 0.6, 0.02);
  EXPECT_NEAR(std::sqrt(fit.lobes[0].xx), 0.07, 0.02);
  EXPECT_GT(fit.lobes[0].weight, 0.8) << "the BRDF explains almost nothing of the blob";
}

TEST(CeilingFit, AFlatTargetGainsNothingAndLosesLittle) {
  // f proportional to the BRDF's density: BRDF sampling has zero variance, so every model can
  // only add some; what it adds must stay small against I^2.
  for (bool lambert : {false, true}) {
    auto b = [&](double u, double v) { return lambert ? lambertPdf(u, v) : kUniformPdf; };
    auto samples = probe(
        1024, [&](double u, double v) { return 0.8 * b(u, v); }, b);
    PixelResult r = evaluatePixel(samples, {});
    ASSERT_TRUE(r.valid);
    expectFinite(r);
    double i2 = r.integral * r.integral;
    EXPECT_LT(r.variance[0], 1e-6 * i2);
    // The histogram's cells hold ~8 fit samples each here: their noise is its variance.
    for (size_t m = 1; m < r.variance.size(); ++m) {
      double limit = m == index("hist8") ? 0.2 : 0.05;
      EXPECT_LT(r.variance[m], limit * i2) << ceilingModelNames()[m] << (lambert ? " lambert" : "");
    }
  }
  // A flat target with a mild texture under a uniform BRDF: V_brdf is ~2% of I^2, and no model
  // adds more than a few percent of I^2 to it (nor, lacking structure, removes much).
  for (uint32_t seed : {7u, 8u, 9u}) {
    auto samples = probe(
        1024, [](double u, double v) { return 1.0 + 0.3 * std::sin(6.0 * u) * std::cos(5.0 * v); },
        uniformBrdf, seed);
    PixelResult r = evaluatePixel(samples, {});
    ASSERT_TRUE(r.valid);
    double i2 = r.integral * r.integral;
    for (size_t m = 1; m < r.variance.size(); ++m) {
      double limit = m == index("hist8") ? 0.2 : 0.05;
      EXPECT_LT(r.variance[m] - r.variance[0], limit * i2) << ceilingModelNames()[m];
      EXPECT_LT(ratio(r, m), 2.0) << ceilingModelNames()[m];
    }
  }
}

TEST(CeilingFit, TwoBlobsNeedTwoLobes) {
  auto samples = probe(
      4096,
      [](double u, double v) {
        return 2.0 * blob(u, v, 0.22, 0.25, 0.05) + 2.0 * blob(u, v, 0.75, 0.7, 0.05);
      },
      uniformBrdf);
  PixelResult r = evaluatePixel(samples, {});
  ASSERT_TRUE(r.valid);
  expectFinite(r);
  double one = ratio(r, index("lobe1-em")), two = ratio(r, index("lobe2-em")),
         four = ratio(r, index("lobe4-em"));
  EXPECT_GT(two, 1.5 * one);
  EXPECT_GT(two, 3.0);
  EXPECT_GT(four, 2.0 * one) << "spare lobes cost some variance, not the second blob";
  EXPECT_GE(ratio(r, index("lobe1-var")), 0.9 * one);
}

TEST(CeilingFit, DegenerateInputsGiveFiniteResults) {
  // No light at all: not scored, the fits fall back to the BRDF.
  auto dark = probe(
      256, [](double, double) { return 0.0; }, uniformBrdf);
  PixelResult r = evaluatePixel(dark, {});
  EXPECT_FALSE(r.valid);
  expectFinite(r);
  EXPECT_TRUE(fitEm(dark, 1).lobes.empty());
  EXPECT_TRUE(fitEm(dark, 4).lobes.empty());
  EXPECT_TRUE(fitLowVariance(dark).lobes.empty());
  EXPECT_EQ(fitHistogram(dark).cells, 0);

  // One enormous sample among ordinary ones.
  auto spike = probe(
      512, [](double, double) { return 1.0; }, uniformBrdf);
  spike[17].f = 1e30f;
  r = evaluatePixel(spike, {});
  EXPECT_TRUE(r.valid);
  expectFinite(r);

  // Every sample on the square's edges and corners, and a point mass.
  std::vector<Sample> edges;
  for (int i = 0; i < 256; ++i) {
    float t = float(i % 16) / 15.0f;
    float u = i % 4 == 0 ? 0.0f : i % 4 == 1 ? 1.0f : t, v = i % 4 >= 2 ? float(i % 2) : t;
    edges.push_back({u, v, 1.0f + float(i % 3), float(kUniformPdf)});
  }
  r = evaluatePixel(edges, {});
  EXPECT_TRUE(r.valid);
  expectFinite(r);
  std::vector<Sample> point(256, Sample{0.5f, 0.5f, 2.0f, 0.0f});
  r = evaluatePixel(point, {});
  expectFinite(r);
  for (const Model& m : {fitEm(point, 1), fitEm(point, 4), fitLowVariance(point)}) {
    for (const Lobe& l : m.lobes) {
      EXPECT_GT(l.xx * l.yy - l.xy * l.xy, 0.0) << "the variance floor keeps the lobe invertible";
      EXPECT_TRUE(std::isfinite(gaussianSquarePdf(l, 0.5, 0.5)));
    }
  }

  // Not-a-number inputs count as zero; a background pixel is not scored.
  auto broken = probe(
      256, [](double, double) { return 1.0; }, uniformBrdf);
  broken[3].f = std::nanf("");
  broken[4].b = std::nanf("");
  broken[5].u = std::nanf("");
  r = evaluatePixel(broken, {});
  EXPECT_TRUE(r.valid);
  expectFinite(r);
  broken[0].f = -1.0f;
  EXPECT_FALSE(evaluatePixel(broken, {}).valid);
  EXPECT_FALSE(evaluatePixel(std::vector<Sample>{}, {}).valid);
}

TEST(CeilingFit, OnlineLobesFollowTheShaderRules) {
  // guiding.glsl's lobeFromMoments: mean clamped, 1e-4 added, |correlation| <= 0.99.
  const float moments[4] = {1.2f, 0.5f, 1.44f, 0.26f};
  Lobe l = lobeFromMoments(moments, 0.9f, 1.5f);
  EXPECT_DOUBLE_EQ(l.meanX, 1.0);
  EXPECT_NEAR(l.xx, 1.44 - 1.0 + 1e-4, 1e-6);
  EXPECT_NEAR(l.yy, 0.01 + 1e-4, 1e-6);
  EXPECT_NEAR(l.xy, 0.99 * std::sqrt(l.xx * l.yy), 1e-9);
  EXPECT_DOUBLE_EQ(l.weight, 1.0);
  // An online model is scored on all samples and, being given, beats the BRDF on its blob.
  auto samples = probe(
      1024, [](double u, double v) { return blob(u, v, 0.5, 0.5, 0.1); }, uniformBrdf);
  const float good[4] = {0.5f, 0.5f, 0.26f, 0.26f};
  Model online{{lobeFromMoments(good, 0.25f, 0.9f)}};
  Model bad{{lobeFromMoments(std::array<float, 4>{0.05f, 0.95f, 0.0026f, 0.9026f}.data(), 0.0475f,
                             0.95f)}};
  PixelResult r = evaluatePixel(samples, std::vector<Model>{online, bad});
  ASSERT_TRUE(r.valid);
  ASSERT_EQ(r.variance.size(), ceilingModelNames().size() + 2);
  EXPECT_GT(ratio(r, ceilingModelNames().size()), 2.0);
  EXPECT_LT(ratio(r, ceilingModelNames().size() + 1), 1.0) << "a lobe off the light adds variance";
}

TEST(CeilingFit, NeighboursSharpenTheFit) {
  // A few own samples of a blob: the fit on them alone is noisy; the same blob's samples from
  // neighbours (scaled to a unit mean, as the bench passes them) make it a good one.
  auto target = [](double u, double v) { return 0.05 + blob(u, v, 0.6, 0.35, 0.06); };
  auto own = probe(128, target, uniformBrdf, 11);
  auto others = probe(2048, target, uniformBrdf, 12);
  double mean = 0.0;
  for (const Sample& s : others) mean += s.f / double(others.size());
  std::vector<Sample> pooled;
  for (const Sample& s : others) pooled.push_back({s.u, s.v, float(s.f / mean), s.b});
  PixelResult alone = evaluatePixel(own, {});
  PixelResult shared = evaluatePixel(own, {}, &pooled);
  ASSERT_TRUE(alone.valid && shared.valid);
  auto names = ceilingModelNames(5);
  ASSERT_EQ(shared.variance.size(), names.size());
  EXPECT_EQ(names[kPerPixelModels + 1], "lobe1-var/5x5");
  for (size_t m = 1; m < kPerPixelModels; ++m) {
    EXPECT_DOUBLE_EQ(shared.variance[m], alone.variance[m]) << "per-pixel fits ignore neighbours";
    EXPECT_GT(ratio(shared, kPerPixelModels + m - 1), ratio(shared, m)) << names[m];
  }
  EXPECT_GT(ratio(shared, kPerPixelModels + 1), 2.0);
  expectFinite(shared);
  // No neighbour at all: the pooled fits are the per-pixel ones.
  std::vector<Sample> none;
  PixelResult empty = evaluatePixel(own, {}, &none);
  for (size_t m = 1; m < kPerPixelModels; ++m)
    EXPECT_NEAR(empty.variance[kPerPixelModels + m - 1], empty.variance[m],
                1e-6 * (empty.variance[m] + 1.0));
}

TEST(CeilingFit, FramesMatchTheShaders) {
  // Square -> hemisphere -> square is the identity, the lift keeps z = 1 - r^2, and frames
  // are orthonormal and right-handed, so neighbours' samples rotate between frames exactly.
  for (double u : {0.0, 0.1, 0.5, 0.73, 1.0}) {
    for (double v : {0.0, 0.26, 0.5, 0.9, 1.0}) {
      Vec3 w = squareToHemisphere(u, v);
      EXPECT_NEAR(w.x * w.x + w.y * w.y + w.z * w.z, 1.0, 1e-12);
      double r = std::max(std::abs(2 * u - 1), std::abs(2 * v - 1));
      EXPECT_NEAR(w.z, 1.0 - r * r, 1e-12);
      double u2, v2;
      hemisphereToSquare(w, u2, v2);
      if (r > 0) {
        EXPECT_NEAR(u2, u, 1e-9) << u << "," << v;
        EXPECT_NEAR(v2, v, 1e-9) << u << "," << v;
      }
    }
  }
  for (Vec3 n :
       {Vec3{0, 0, 1}, Vec3{0, 0, -1}, Vec3{0.6, 0, 0.8}, Vec3{0, 1, 0}, Vec3{-0.48, 0.6, -0.64}}) {
    Vec3 t, b;
    orthonormalBasis(n, t, b);
    auto dot = [](Vec3 a, Vec3 c) { return a.x * c.x + a.y * c.y + a.z * c.z; };
    EXPECT_NEAR(dot(t, t), 1.0, 1e-12);
    EXPECT_NEAR(dot(b, b), 1.0, 1e-12);
    EXPECT_NEAR(dot(t, b), 0.0, 1e-12);
    EXPECT_NEAR(dot(t, n), 0.0, 1e-12);
    Vec3 cross{t.y * b.z - t.z * b.y, t.z * b.x - t.x * b.z, t.x * b.y - t.y * b.x};
    EXPECT_NEAR(dot(cross, n), 1.0, 1e-12);
  }
}

TEST(CeilingFit, MisWeightsFollowTheDensity) {
  // A small bright light (a disk of the square, radius 0.05 around (0.7, 0.3)) seen by a
  // uniform-BRDF surface: the bounce finds its emission e with light pdf l, next-event
  // estimation samples it uniformly. Whatever the first-bounce density, the MIS-weighted parts
  // add up to the same first-hit integral (MIS is unbiased), and a lobe on the light moves
  // work from next-event estimation to the bounce.
  const double cu = 0.7, cv = 0.3, radius = 0.05, radiance = 50.0;
  const double lightPdf =
      1.0 / (kPi * radius * radius * 2.0 * kPi);  // uniform over its solid angle
  const double brdfCos = 0.2;
  std::mt19937 rng(5);
  std::uniform_real_distribution<double> uniform(0.0, 1.0);
  std::vector<Sample> samples;
  for (int i = 0; i < 20000; ++i) {
    Sample s;
    s.u = float(uniform(rng));
    s.v = float(uniform(rng));
    s.b = float(kUniformPdf);
    s.f = 0.1f;  // some indirect light everywhere
    double du = s.u - cu, dv = s.v - cv;
    if (du * du + dv * dv < radius * radius) {
      s.e = float(radiance * brdfCos);
      s.l = float(lightPdf);
    }
    double r = radius * std::sqrt(uniform(rng)), phi = 2.0 * kPi * uniform(rng);
    s.nu = float(cu + r * std::cos(phi));
    s.nv = float(cv + r * std::sin(phi));
    s.g = float(radiance * brdfCos / lightPdf);
    s.gl = float(lightPdf);
    s.nb = float(kUniformPdf);
    samples.push_back(s);
  }
  Model onLight{{Lobe{cu, cv, radius * radius, 0.0, radius * radius, 0.9}}};
  auto integralUnder = [&](const Model& m) {
    double sum = 0.0;
    for (const Sample& s : samples) {
      double p = m.pdf(s);
      double w = p * p / (p * p + double(s.l) * s.l);
      Sample atLight = s;
      atLight.u = s.nu;
      atLight.v = s.nv;
      atLight.b = s.nb;
      double pl = m.pdf(atLight);
      sum += (s.f + s.e * w) / kUniformPdf +
             s.g * (double(s.gl) * s.gl / (pl * pl + double(s.gl) * s.gl));
    }
    return sum / double(samples.size());
  };
  double exact = 0.1 / kUniformPdf + radiance * brdfCos / (lightPdf);  // indirect + light
  EXPECT_NEAR(firstHitIntegral(samples), exact, 0.03 * exact);
  EXPECT_NEAR(integralUnder(onLight), exact, 0.03 * exact);
  // Both strategies are good at this light: the lobe gains little, never the 1/(solid angle)
  // it would without MIS.
  double brdf = firstHitVariance(samples, Model{}), lobe = firstHitVariance(samples, onLight);
  EXPECT_TRUE(std::isfinite(brdf) && std::isfinite(lobe));
  EXPECT_GT(lobe, 0.0);
  EXPECT_LT(brdf / lobe, 3.0);
}

TEST(CeilingFit, AggregatesWeighPixelsLikeRelMse) {
  std::vector<PixelResult> pixels(3);
  pixels[0] = {true, 20, 1.0, {2.0, 1.0}};
  pixels[1] = {true, 20, 0.0, {0.02, 0.01}};
  pixels[2] = {false, 0, 0.0, {5.0, 0.0}};  // not scored
  auto a = aggregate(pixels);
  ASSERT_EQ(a.size(), 2u);
  EXPECT_EQ(a[1].pixels, 2);
  EXPECT_NEAR(*a[1].ratio, (2.0 / 1.01 + 0.02 / 0.01) / (1.0 / 1.01 + 0.01 / 0.01), 1e-12);
  EXPECT_NEAR(*a[1].medianRatio, 2.0, 1e-4);
  EXPECT_NEAR(*a[0].ratio, 1.0, 1e-12);
  auto only = aggregate(pixels, {false, true, true});
  EXPECT_EQ(only[1].pixels, 1);
  EXPECT_FALSE(aggregate(pixels, {false, false, false})[1].ratio.has_value());
  EXPECT_NEAR(*ceilingFraction(2.0, 4.0), 0.5 / 0.75, 1e-12);
  EXPECT_NEAR(*ceilingFraction(4.0, 4.0), 1.0, 1e-12);
  EXPECT_LT(*ceilingFraction(0.5, 4.0), 0.0);
  EXPECT_FALSE(ceilingFraction(2.0, 1.0).has_value()) << "nothing to remove: undefined";
  EXPECT_FALSE(ceilingFraction(std::nullopt, 2.0).has_value());
}

// The probe's parts, reweighted for the uniform density that drew them, add up to the pixel
// the trace wrote in the same frame (its colour without the emission the camera sees): the
// layout is what ceiling_fit.h reads, and nothing of the estimator is missing from it. On the
// Cornell box (emissive triangles, light sampled) and Sponza (sun and sky).
class CeilingProbe : public GraphTest {};

TEST_F(CeilingProbe, PartsAddUpToThePixel) {
  for (const char* name : {"cornell-box", "sponza"}) {
    auto scene = providedScene(name);
    GpuScene gpu(device, scene);
    GraphDesc desc = GraphDesc::load(sourceDir() / "graphs/pt.json");
    desc.setParam("trace", "firstBounce", "uniform");
    desc.setParam("trace", "vplMisWeighted", true);
    desc.outputs.push_back({"gbuffer", "emissive", "test"});
    GraphOptions options;
    options.width = options.height = 16;
    options.scene = &gpu;
    Graph graph(device, registry, *shaders, desc, options);
    for (int frame = 0; frame < 2; ++frame) {
      graph.execute();
      Buffer& probe = graph.buffer("trace.probe");
      ASSERT_EQ(probe.size, 16u * 16u * 48u);
      std::vector<float> probeValues = readBuffer<float>(device, probe);
      const float* v = probeValues.data();
      std::vector<float> color = readTexture(device, graph.texture("trace.color"));
      std::vector<float> emissive = readTexture(device, graph.texture("gbuffer.emissive"));
      auto luminance = [](const float* c) { return 0.2126 * c[0] + 0.7152 * c[1] + 0.0722 * c[2]; };
      auto power = [](double a, double b) { return b > 0.0 ? a * a / (a * a + b * b) : 1.0; };
      int surfaces = 0, lit = 0;
      for (int p = 0; p < 16 * 16; ++p) {
        const float* s = v + 12 * p;
        if (s[2] < 0.0f) continue;  // background
        ++surfaces;
        double bounce = (s[2] + s[4] * power(kUniformPdf, s[5])) / kUniformPdf;
        double nextEvent = s[8] * (s[9] < 0.0f ? 1.0 : power(s[9], kUniformPdf));
        double pixel = luminance(&color[4 * p]) - luminance(&emissive[4 * p]);
        lit += pixel > 0.0;
        EXPECT_NEAR(bounce + nextEvent, pixel, 1e-3 * std::abs(pixel) + 1e-5)
            << name << " pixel " << p << " frame " << frame;
      }
      EXPECT_GT(surfaces, 100) << name;
      EXPECT_GT(lit, surfaces / 8) << name;
    }
  }
}

TEST(CeilingBench, RunsOnATinyCornellBox) {
  auto dir = tempDir("bench-ceiling");
  std::ofstream(dir / "tiny.json") << R"({"name": "tiny", "size": [16, 16], "probeFrames": 32,
      "maxBounces": 2, "trainFrames": 4, "scenes": ["cornell-box"], "crop": [4, 4, 8, 8],
      "configs": [{"name": "pg", "graph": "pg.json", "params": []}]})";
  cli::CommonOptions common;
  common.validate = true;
  common.device = "lavapipe";
  ASSERT_EQ(cli::benchCeiling(common, (dir / "tiny.json").string(), (dir / "out").string()), 0);
  std::ifstream md(dir / "out" / "tiny.md");
  std::stringstream text;
  text << md.rdbuf();
  for (const char* row :
       {"| brdf |", "| lobe1-em |", "| lobe1-var |", "| lobe4-em |", "| hist8 |",
        "| lobe1-var/5x5 |", "| hist8/5x5 |", "| online:pg |", "## How to read it"})
    EXPECT_THAT(text.str(), HasSubstr(row));
  // Undefined values print as a dash, never as nan or inf.
  std::regex notANumber("\\b(nan|inf)\\b", std::regex::icase);
  EXPECT_FALSE(std::regex_search(text.str(), notANumber)) << text.str();
  std::ifstream csv(dir / "out" / "tiny.csv");
  std::string line;
  int rows = 0;
  while (std::getline(csv, line)) {
    rows += line.rfind("cornell-box,", 0) == 0;
    EXPECT_FALSE(std::regex_search(line, notANumber)) << line;
  }
  // The BRDF, five per-pixel fits, five pooled 5x5 ones and one online, image and crop.
  EXPECT_EQ(rows, 12 * 2);
}

TEST(CeilingBench, SpecErrorsNameTheFileAndField) {
  auto dir = tempDir("bench-ceiling-errors");
  auto error = [&](const std::string& json) {
    std::ofstream(dir / "bad.json") << json;
    try {
      cli::benchCeiling({}, (dir / "bad.json").string(), (dir / "out").string());
    } catch (const Error& e) {
      return std::string(e.what());
    }
    return std::string();
  };
  EXPECT_THAT(error(R"({"scenes": ["cornell-box"], "probeFrames": "many"})"),
              HasSubstr("bad.json: probeFrames: expected an integer"));
  EXPECT_THAT(error(R"({"scenes": ["cornell-box"], "probeFrames": 33})"),
              HasSubstr("probeFrames: expected an even number"));
  EXPECT_THAT(error(R"({"scenes": ["cornell-box"], "fitWindow": 4})"),
              HasSubstr("fitWindow: expected an odd number"));
  EXPECT_THAT(error(R"({"scenes": ["no-such-scene"]})"), HasSubstr("scenes[0]: no scene"));
  EXPECT_THAT(error(R"({"scenes": ["cornell-box"], "crop": [0, 0, 500, 5]})"),
              HasSubstr("crop: the box must"));
  EXPECT_THAT(error(R"({"scenes": ["cornell-box"], "config": []})"),
              HasSubstr("config: unknown field"));
  EXPECT_THAT(
      error(R"({"scenes": ["cornell-box"], "configs": [{"name": "x", "graph": "no.json"}]})"),
      HasSubstr("configs[0].graph: no graph 'no.json'"));
}

}  // namespace
}  // namespace guidegraph::test
