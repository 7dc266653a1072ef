// Light sampling: alias tables (guidegraph/sampling_tables.h), environment maps by luminance
// and emissive triangles picked by power, against their pdfs and closed forms.
#include <algorithm>
#include <array>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <limits>
#include <memory>
#include <numbers>
#include <random>
#include <span>
#include <vector>

#include "guidegraph/gpu_scene.h"
#include "guidegraph/sampling_tables.h"
#include "sampling_harness.h"

namespace guidegraph::test {
namespace {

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

// ---- Light sampling: emissive triangles picked by power, points uniform by area -----------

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
