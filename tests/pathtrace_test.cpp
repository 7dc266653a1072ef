// The unguided path tracer against closed forms: white furnace, a diffuse plane under a
// uniform sky and under the sun, 1/N convergence, and scene feature permutations.
#include <array>
#include <cmath>
#include <numbers>

#include "guidegraph/gpu_scene.h"
#include "guidegraph/resource.h"
#include "test_common.h"

namespace guidegraph::test {
namespace {

using ::testing::HasSubstr;

Material lambert(glm::vec3 albedo) {
  Material m;
  m.name = "lambert";
  m.baseColorFactor = glm::vec4(albedo, 1.0f);
  m.metallicFactor = 0.0f;
  m.roughnessFactor = 1.0f;
  m.specularFactor = 0.0f;  // no specular layer: pure Lambert
  return m;
}

// Appends one triangle with per-corner normals, material 0.
void addTriangle(Scene& s, const std::array<glm::vec3, 3>& corners,
                 const std::array<glm::vec3, 3>& normals) {
  uint32_t base = uint32_t(s.vertices.size());
  for (int i = 0; i < 3; ++i) {
    Vertex v;
    v.position = corners[size_t(i)];
    v.normal = normals[size_t(i)];
    s.vertices.push_back(v);
    s.bounds.extend(v.position);
  }
  s.indices.insert(s.indices.end(), {base, base + 1, base + 2});
  s.triangleMaterials.push_back(0);
}

// A UV sphere of radius 1 at the origin with smooth normals.
Scene sphereScene(glm::vec3 albedo) {
  Scene s;
  s.sourcePath = "furnace";
  s.materials.push_back(lambert(albedo));
  constexpr int rings = 48, segments = 96;
  auto point = [](int i, int j) {
    float theta = float(i) / rings * std::numbers::pi_v<float>;
    float phi = float(j) / segments * 2.0f * std::numbers::pi_v<float>;
    return glm::vec3(std::sin(theta) * std::cos(phi), std::cos(theta),
                     std::sin(theta) * std::sin(phi));
  };
  for (int i = 0; i < rings; ++i) {
    for (int j = 0; j < segments; ++j) {
      glm::vec3 p00 = point(i, j), p01 = point(i, j + 1), p10 = point(i + 1, j),
                p11 = point(i + 1, j + 1);
      // On a unit sphere the smooth normal is the position.
      auto add = [&](glm::vec3 a, glm::vec3 b, glm::vec3 c) {
        addTriangle(s, {a, b, c}, {a, b, c});
      };
      if (i > 0) add(p00, p11, p01);
      if (i < rings - 1) add(p00, p10, p11);
    }
  }
  s.camera.position = {0.0f, 0.0f, 3.0f};
  s.camera.target = {0.0f, 0.0f, 0.0f};
  s.camera.verticalFovDegrees = 30.0f;
  return s;
}

EnvironmentMap uniformSky(float radiance) {
  EnvironmentMap env;
  env.path = "uniform";
  env.width = 16;
  env.height = 8;
  env.rgb.assign(size_t(env.width) * env.height * 3, radiance);
  return env;
}

// A 20 x 20 square at y = 0 seen from above.
Scene planeScene(glm::vec3 albedo) {
  Scene s;
  s.sourcePath = "plane";
  s.materials.push_back(lambert(albedo));
  glm::vec3 n(0, 1, 0);
  addTriangle(s, {glm::vec3(-10, 0, -10), glm::vec3(-10, 0, 10), glm::vec3(10, 0, 10)}, {n, n, n});
  addTriangle(s, {glm::vec3(-10, 0, -10), glm::vec3(10, 0, 10), glm::vec3(10, 0, -10)}, {n, n, n});
  s.camera.position = {0.0f, 3.0f, 0.01f};
  s.camera.target = {0.0f, 0.0f, 0.0f};
  s.camera.verticalFovDegrees = 40.0f;
  return s;
}

const char* kAccumulated = R"({
  "passes": {
    "gbuffer": { "type": "GBuffer" },
    "trace": { "type": "GuidedPathTrace", "params": { "maxBounces": 6 } },
    "accumulate": { "type": "Accumulate" }
  },
  "edges": [
    ["gbuffer.posW", "trace.posW"], ["gbuffer.normW", "trace.normW"],
    ["gbuffer.faceNormalW", "trace.faceNormalW"], ["gbuffer.baseColor", "trace.baseColor"],
    ["gbuffer.specRough", "trace.specRough"], ["gbuffer.emissive", "trace.emissive"],
    ["trace.color", "accumulate.input"]
  ],
  "outputs": ["accumulate.output", "gbuffer.posW", "trace.color"]
})";

// kAccumulated with other GuidedPathTrace parameters.
std::string accumulatedWith(const std::string& traceParams) {
  std::string json = kAccumulated;
  const std::string from = R"({ "maxBounces": 6 })";
  json.replace(json.find(from), from.size(), traceParams);
  return json;
}

// Inside a closed diffuse sphere of albedo rho whose every triangle emits Le: each bounce
// adds Le times rho^k, so deep paths carry much of the image.
Scene insideEmissiveSphere(float rho, float emission) {
  Scene s = sphereScene(glm::vec3(rho));
  // Turn it inside out: reverse winding, normals pointing to the centre.
  for (size_t t = 0; t + 2 < s.indices.size(); t += 3)
    std::swap(s.indices[t + 1], s.indices[t + 2]);
  for (Vertex& v : s.vertices) v.normal = -v.normal;
  s.materials[0].emissiveFactor = glm::vec3(emission);
  s.materials[0].doubleSided = true;
  s.emissiveTriangles = findEmissiveTriangles(s);
  s.camera.position = {0.0f, 0.0f, 0.0f};
  s.camera.target = {0.0f, 0.0f, 1.0f};
  s.camera.verticalFovDegrees = 60.0f;
  return s;
}

class PathTrace : public GraphTest {
 protected:
  // Mean colour over the pixels where geometry was hit, after `frames` accumulated frames.
  struct Result {
    glm::dvec3 mean{0.0};
    size_t pixels = 0;
    std::vector<float> image;
    std::vector<float> posW;
  };
  Result render(GpuScene& scene, uint32_t frames, uint32_t size = 32, uint32_t seed = 0,
                const std::string& json = kAccumulated) {
    GraphOptions options;
    options.width = options.height = size;
    options.scene = &scene;
    options.seed = seed;
    Graph graph(device, registry, *shaders, GraphDesc::parse(json, "accumulated.json"), options);
    for (uint32_t f = 0; f < frames; ++f) graph.execute();
    Result r;
    r.image = readTexture(device, graph.texture("accumulate.output"));
    r.posW = readTexture(device, graph.texture("gbuffer.posW"));
    for (size_t i = 0; i < r.image.size() / 4; ++i) {
      if (r.posW[4 * i + 3] == 0.0f) continue;
      r.mean += glm::dvec3(r.image[4 * i], r.image[4 * i + 1], r.image[4 * i + 2]);
      ++r.pixels;
    }
    if (r.pixels) r.mean /= double(r.pixels);
    return r;
  }
};

TEST_F(PathTrace, WhiteFurnaceDiffuseSphereReturnsTheSky) {
  Scene s = sphereScene(glm::vec3(1.0f));
  s.environment = uniformSky(1.0f);
  GpuScene scene(device, std::make_shared<const Scene>(std::move(s)));
  Result r = render(scene, 64);
  ASSERT_GT(r.pixels, 100u);
  for (int c = 0; c < 3; ++c) EXPECT_NEAR(r.mean[c], 1.0, 0.01) << "channel " << c;
  // Per pixel too: no pixel far from 1 (a MIS or pdf mistake shows up at grazing angles).
  size_t bad = 0;
  for (size_t i = 0; i < r.image.size() / 4; ++i) {
    if (r.posW[4 * i + 3] != 0.0f && std::abs(r.image[4 * i] - 1.0f) > 0.15f) ++bad;
  }
  EXPECT_LT(bad, r.pixels / 50) << bad << " of " << r.pixels << " pixels are off by > 15%";
}

TEST_F(PathTrace, WhiteFurnaceGlossyLosesOnlySingleScatteringEnergy) {
  Scene s = sphereScene(glm::vec3(1.0f));
  s.materials[0].metallicFactor = 1.0f;
  s.materials[0].roughnessFactor = 0.5f;
  s.materials[0].specularFactor = 1.0f;
  s.environment = uniformSky(1.0f);
  GpuScene scene(device, std::make_shared<const Scene>(std::move(s)));
  Result r = render(scene, 32);
  // A white GGX conductor reflects at most all; single scattering loses a few percent at
  // roughness 0.5 (more at grazing angles), never gains.
  EXPECT_LE(r.mean.x, 1.005);
  EXPECT_GT(r.mean.x, 0.85);
}

TEST_F(PathTrace, DiffusePlaneUnderUniformSkyIsAlbedoTimesSky) {
  Scene s = planeScene(glm::vec3(0.5f, 0.25f, 0.75f));
  s.environment = uniformSky(2.0f);
  GpuScene scene(device, std::make_shared<const Scene>(std::move(s)));
  Result r = render(scene, 64);
  ASSERT_GT(r.pixels, 500u);
  EXPECT_NEAR(r.mean.x, 1.0, 0.01);
  EXPECT_NEAR(r.mean.y, 0.5, 0.005);
  EXPECT_NEAR(r.mean.z, 1.5, 0.015);
}

// A sky with one small bright patch: light sampling must find it (else fireflies and a wrong
// mean). The expected radiance integrates the map on the CPU: rho / pi * sum L cos dOmega.
TEST_F(PathTrace, DiffusePlaneUnderAPeakedSkyMatchesTheIntegratedMap) {
  Scene s = planeScene(glm::vec3(0.5f));
  EnvironmentMap env;
  env.path = "peaked";
  env.width = 64;
  env.height = 32;
  env.rgb.assign(size_t(env.width) * env.height * 3, 0.05f);
  for (uint32_t y = 6; y < 8; ++y) {
    for (uint32_t x = 40; x < 42; ++x) {
      for (int c = 0; c < 3; ++c) env.rgb[(size_t(y) * env.width + x) * 3 + size_t(c)] = 500.0f;
    }
  }
  double irradiance = 0.0;
  for (uint32_t y = 0; y < env.height; ++y) {
    double theta0 = double(y) / env.height * std::numbers::pi,
           theta1 = double(y + 1) / env.height * std::numbers::pi;
    // Exact integral of cos(theta) sin(theta) over the row for a +Y normal.
    double rowWeight =
        0.5 * (std::sin(theta1) * std::sin(theta1) - std::sin(theta0) * std::sin(theta0));
    if (theta1 > std::numbers::pi / 2)
      rowWeight =
          theta0 < std::numbers::pi / 2 ? 0.5 * (1.0 - std::sin(theta0) * std::sin(theta0)) : 0.0;
    for (uint32_t x = 0; x < env.width; ++x) {
      irradiance +=
          env.rgb[(size_t(y) * env.width + x) * 3] * rowWeight * 2.0 * std::numbers::pi / env.width;
    }
  }
  s.environment = env;
  GpuScene scene(device, std::make_shared<const Scene>(std::move(s)));
  Result r = render(scene, 64);
  double expected = 0.5 / std::numbers::pi * irradiance;
  EXPECT_NEAR(r.mean.x, expected, expected * 0.02);
  // Importance sampling keeps the per-pixel spread small; BSDF-only sampling would not.
  double variance = 0.0;
  for (size_t i = 0; i < r.image.size() / 4; ++i) {
    if (r.posW[4 * i + 3] != 0.0f) variance += std::pow(r.image[4 * i] - r.mean.x, 2);
  }
  variance /= double(r.pixels);
  EXPECT_LT(std::sqrt(variance), 0.1 * expected) << "relative spread per pixel after 64 frames";
}

TEST_F(PathTrace, DiffusePlaneUnderTheSunIsRhoOverPiTimesIrradiance) {
  Scene s = planeScene(glm::vec3(0.6f));
  Sun sun;
  sun.direction = glm::normalize(glm::vec3(0.3f, 1.0f, 0.2f));
  sun.radiance = glm::vec3(1000.0f);
  sun.angularDiameterDegrees = 2.0f;
  s.sun = sun;
  GpuScene scene(device, std::make_shared<const Scene>(std::move(s)));
  Result r = render(scene, 16);
  // E = L * solid angle of the disc * cos(theta), exact for a disc this small to ~1e-4.
  double halfAngle = 1.0 * std::numbers::pi / 180.0;
  double solidAngle = 2.0 * std::numbers::pi * (1.0 - std::cos(halfAngle));
  double expected = 0.6 / std::numbers::pi * 1000.0 * solidAngle * double(sun.direction.y);
  EXPECT_NEAR(r.mean.x, expected, expected * 0.01);
}

// Russian roulette from the first bounce on, over many bounces, against no roulette: the
// same mean within the noise (a survivor must carry 1 / P(survive)), and both the closed
// form Le * sum_k rho^k of the emissive sphere.
TEST_F(PathTrace, DeepPathRouletteIsUnbiased) {
  constexpr float kRho = 0.8f, kLe = 0.25f;
  constexpr int kBounces = 24;
  GpuScene scene(device, std::make_shared<const Scene>(insideEmissiveSphere(kRho, kLe)));
  auto mean = [&](int rouletteDepth, uint32_t seed) {
    std::string params = R"({ "maxBounces": )" + std::to_string(kBounces) +
                         R"(, "rouletteDepth": )" + std::to_string(rouletteDepth) + " }";
    return render(scene, 96, 24, seed, accumulatedWith(params)).mean;
  };
  glm::dvec3 roulette = mean(1, 11), full = mean(64, 12);
  double expected = 0.0;
  for (int k = 0; k <= kBounces; ++k) expected += kLe * std::pow(kRho, k);
  for (int c = 0; c < 3; ++c) {
    EXPECT_NEAR(full[c], expected, 0.03 * expected) << "channel " << c;
    EXPECT_NEAR(roulette[c], full[c], 0.03 * full[c]) << "channel " << c;
  }
}

TEST_F(PathTrace, ErrorFallsAsOneOverN) {
  auto scene = std::make_shared<const Scene>(
      loadScene(sourceDir() / "samples/scenes/cornell-box/cornell-box.gltf"));
  GpuScene gpu(device, scene);
  // A converged reference from another seed, then the MSE of short runs against it.
  Result reference = render(gpu, 1024, 24, 1000);
  auto mse = [&](uint32_t frames) {
    double sum = 0.0;
    int runs = 3;
    for (int run = 0; run < runs; ++run) {
      Result r = render(gpu, frames, 24, uint32_t(run * 7919 + 1));
      for (size_t i = 0; i < r.image.size(); ++i) {
        if (i % 4 == 3) continue;
        double d = r.image[i] - reference.image[i];
        sum += d * d;
      }
    }
    return sum / runs;
  };
  double e4 = mse(4), e16 = mse(16), e64 = mse(64);
  // Each 4x more samples should cut the error 4x (the reference's own error is 16x smaller).
  EXPECT_NEAR(e4 / e16, 4.0, 1.6) << e4 << " " << e16;
  EXPECT_NEAR(e16 / e64, 4.0, 1.6) << e16 << " " << e64;
}

TEST_F(PathTrace, ForcingEveryFeatureOnGivesTheSameImage) {
  auto scene = std::make_shared<const Scene>(
      loadScene(sourceDir() / "samples/scenes/cornell-box/cornell-box.gltf"));
  GpuScene detected(device, scene);
  GpuScene forced(device, scene);
  forced.setForceAllFeatures(true);
  EXPECT_NE(detected.defines().size(), forced.defines().size());
  Result a = render(detected, 256, 16, 1);
  Result b = render(forced, 256, 16, 2);
  // Same estimator, independent seeds: the means agree within noise.
  for (int c = 0; c < 3; ++c) EXPECT_NEAR(a.mean[c], b.mean[c], 0.03 * a.mean[c] + 1e-3);
}

// Scenes whose geometry exceeds a storage-buffer descriptor (128 MiB on lavapipe) are read
// through buffer device addresses; forcing that path on a small scene must change nothing.
TEST_F(PathTrace, BufferAddressPathGivesTheSameImage) {
  auto scene = std::make_shared<const Scene>(
      loadScene(sourceDir() / "samples/scenes/cornell-box/cornell-box.gltf"));
  GpuScene descriptors(device, scene);
  GpuSceneOptions options;
  options.forceBufferAddresses = true;
  GpuScene addresses(device, scene, options);
  EXPECT_EQ(addresses.defines().count("SCENE_BUFFER_ADDRESSES"), 1u);
  EXPECT_EQ(descriptors.defines().count("SCENE_BUFFER_ADDRESSES"), 0u);
  Result a = render(descriptors, 2, 16, 5);
  Result b = render(addresses, 2, 16, 5);
  ASSERT_EQ(a.image.size(), b.image.size());
  for (size_t i = 0; i < a.image.size(); ++i) ASSERT_NEAR(a.image[i], b.image[i], 1e-5) << i;
}

TEST_F(PathTrace, NoNanOrInfAnywhere) {
  auto scene = std::make_shared<const Scene>(
      loadScene(sourceDir() / "samples/scenes/cornell-box/cornell-box.gltf"));
  GpuScene gpu(device, scene);
  Result r = render(gpu, 4, 32);
  for (float v : r.image) ASSERT_TRUE(std::isfinite(v));
}

TEST_F(PathTrace, PassesWithoutASceneSayWhatIsMissing) {
  std::string e = compileError(kAccumulated);
  EXPECT_THAT(e,
              HasSubstr("passes.gbuffer (GBuffer): GBuffer needs a scene (render with --scene)"));
}

}  // namespace
}  // namespace guidegraph::test
