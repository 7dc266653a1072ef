// The two ways shaders trace rays, VK_KHR_ray_query against the driver's acceleration
// structures and the storage-buffer BVH walk, chosen by DeviceOptions::tracing: the choice
// itself, and hit-for-hit and image agreement between them on the shipped scenes. The
// comparisons skip (saying so) where the driver lacks ray queries, as stock Debian 12's
// Mesa 22.3 does.
#include <cmath>
#include <glm/glm.hpp>
#include <random>

#include "guidegraph/bvh.h"
#include "guidegraph/gpu_scene.h"
#include "harness.h"
#include "test_common.h"

namespace guidegraph::test {
namespace {

DeviceOptions lavapipeOptions(const std::string& tracing) {
  DeviceOptions options;
  options.validation = true;
  options.synchronizationValidation = true;
  options.selection = "lavapipe";
  options.tracing = tracing;
  return options;
}

Device makeDevice(const std::string& tracing) {
  return Device(lavapipeOptions(tracing));
}

// Lavapipe with ray queries, or null (and the reason) where this driver has none.
std::unique_ptr<Device> rayQueryDevice(std::string& why) {
  Device& probe = sharedDevice();
  if (!supportsRayQuery(probe.physicalDevice())) {
    why = probe.name() +
          " has no VK_KHR_ray_query (Mesa 25's lavapipe has it; scripts/setup.sh installs it "
          "from bookworm-backports)";
    return nullptr;
  }
  return std::make_unique<Device>(lavapipeOptions("ray-query"));
}

void expectNoValidationMessages(const Device& device) {
  for (const auto& m : device.validationMessages()) {
    ADD_FAILURE() << "validation " << m.severity << ": " << m.text;
  }
}

TEST(Tracing, ChoiceFollowsTheOptionAndTheDevice) {
  Device bvh(makeDevice("bvh"));
  EXPECT_FALSE(bvh.usesRayQuery());
  // On a CPU device auto keeps the BVH, which measured faster than lavapipe's ray queries.
  Device automatic(makeDevice("auto"));
  if (automatic.isSoftware()) {
    EXPECT_FALSE(automatic.usesRayQuery());
  }
  if (supportsRayQuery(bvh.physicalDevice())) {
    Device rayQuery(makeDevice("ray-query"));
    EXPECT_TRUE(rayQuery.usesRayQuery());
    expectNoValidationMessages(rayQuery);
  } else {
    try {
      makeDevice("ray-query");
      ADD_FAILURE() << "ray-query on a device without it must fail";
    } catch (const Error& e) {
      EXPECT_THAT(e.what(), ::testing::HasSubstr("lacks VK_KHR_ray_query"));
    }
  }
  try {
    makeDevice("sideways");
    ADD_FAILURE() << "an unknown tracing mode must fail";
  } catch (const Error& e) {
    EXPECT_THAT(e.what(), ::testing::HasSubstr("DeviceOptions::tracing 'sideways': expected auto, "
                                               "bvh or ray-query"));
  }
  expectNoValidationMessages(bvh);
  expectNoValidationMessages(automatic);
}

struct TestRays {
  std::vector<Ray> rays;
  std::vector<bool> shadow;  // compared by their any-hit answer, the others by closest hit
};

// Camera rays over the view and rays in random directions from random points inside the
// bounds (closest hit), and shadow rays between random points (any hit, finite tMax).
TestRays makeRays(const Scene& scene, uint32_t perKind, uint32_t seed) {
  std::mt19937 rng(seed);
  std::uniform_real_distribution<float> u(0.0f, 1.0f);
  auto inside = [&] {
    return scene.bounds.min + scene.bounds.diagonal() * glm::vec3(u(rng), u(rng), u(rng));
  };
  auto sphere = [&] {
    float z = 1.0f - 2.0f * u(rng), phi = 6.2831853f * u(rng), r = std::sqrt(1.0f - z * z);
    return glm::vec3(r * std::cos(phi), r * std::sin(phi), z);
  };
  const Camera& c = scene.camera;
  glm::vec3 forward = glm::normalize(c.target - c.position);
  glm::vec3 right = glm::normalize(glm::cross(forward, c.up)), up = glm::cross(right, forward);
  float tanHalf = std::tan(glm::radians(c.verticalFovDegrees) * 0.5f);
  TestRays out;
  auto add = [&](glm::vec3 origin, glm::vec3 direction, float tMax, bool shadow) {
    out.rays.push_back({origin, glm::normalize(direction), 0.0f, tMax});
    out.shadow.push_back(shadow);
  };
  float inf = std::numeric_limits<float>::infinity();
  for (uint32_t i = 0; i < perKind; ++i) {
    glm::vec2 ndc(u(rng) * 2.0f - 1.0f, u(rng) * 2.0f - 1.0f);
    add(c.position, forward + (ndc.x * right * 16.0f / 9.0f + ndc.y * up) * tanHalf, inf, false);
    add(inside(), sphere(), inf, false);
    glm::vec3 a = inside(), b = inside();
    add(a, b - a, glm::length(b - a), true);
  }
  return out;
}

std::vector<TracedRay> traceOn(Device& device, std::shared_ptr<const Scene> scene,
                               const std::vector<Ray>& rays) {
  GpuScene gpu(device, scene);
  ShaderLibrary shaders({sourceDir() / "passes", sourceDir() / "tests" / "shaders"},
                        tempDir("tracing-cache") / "spirv");
  return traceRays(device, shaders, gpu, rays);
}

class TracingAgreement : public ::testing::TestWithParam<const char*> {};

// Both paths find the same triangle at the same distance; they may differ only for rays
// through shared edges, where the driver's triangle test and ours round differently.
TEST_P(TracingAgreement, RayQueriesFindTheBvhHits) {
  std::string why;
  std::unique_ptr<Device> rayQuery = rayQueryDevice(why);
  if (!rayQuery) GTEST_SKIP() << why;
  Device bvh(makeDevice("bvh"));
  auto scene =
      std::string(GetParam()) == "masked-screen" ? maskedScreenScene() : providedScene(GetParam());
  TestRays rays = makeRays(*scene, 4000, 7);
  std::vector<TracedRay> a = traceOn(bvh, scene, rays.rays),
                         b = traceOn(*rayQuery, scene, rays.rays);
  ASSERT_EQ(a.size(), b.size());
  size_t hits = 0, sameTriangle = 0, sameOcclusion = 0, shadowRays = 0, closeT = 0;
  size_t maskedByAlpha = 0;  // closest hits the CPU walk (no alpha test) finds elsewhere
  Bvh cpu = buildBvh(*scene);
  for (size_t i = 0; i < a.size(); ++i) {
    if (rays.shadow[i]) {
      ++shadowRays;
      sameOcclusion += a[i].occluded == b[i].occluded;
      continue;
    }
    constexpr uint32_t kMiss = TracedRay::kNoTriangle;
    if (a[i].triangle == kMiss && b[i].triangle == kMiss) continue;
    ++hits;
    if (a[i].triangle == b[i].triangle) {
      ++sameTriangle;
      closeT += std::abs(a[i].t - b[i].t) <= 1e-4f * a[i].t + 1e-5f &&
                std::abs(a[i].barycentrics.x - b[i].barycentrics.x) +
                        std::abs(a[i].barycentrics.y - b[i].barycentrics.y) <=
                    1e-3f;
    }
    auto reference = intersectClosest(cpu, rays.rays[i]);
    if (a[i].triangle != kMiss && (!reference || reference->triangleIndex != a[i].triangle)) {
      ++maskedByAlpha;
    }
  }
  ASSERT_GT(hits, 1000u);
  EXPECT_GE(double(sameTriangle), 0.999 * double(hits)) << sameTriangle << " of " << hits;
  EXPECT_EQ(closeT, sameTriangle) << "hits on the same triangle at another t or barycentrics";
  EXPECT_GE(double(sameOcclusion), 0.999 * double(shadowRays))
      << sameOcclusion << " of " << shadowRays;
  if (scene->materials.end() !=
      std::find_if(scene->materials.begin(), scene->materials.end(),
                   [](const Material& m) { return m.alphaMode == AlphaMode::Mask; })) {
    // The masks must matter for some rays, or this scene would not test them.
    EXPECT_GT(maskedByAlpha, 10u);
  }
  expectNoValidationMessages(bvh);
  expectNoValidationMessages(*rayQuery);
}

INSTANTIATE_TEST_SUITE_P(ProvidedScenes, TracingAgreement,
                         ::testing::Values("cornell-box", "sponza", "shaderball", "ajar-door",
                                           "masked-screen"));

// The path tracer renders the same image either way: same seeds, same paths, so the images
// differ only where a ray grazes a shared edge.
TEST(Tracing, PathTracedImagesAgree) {
  std::string why;
  std::unique_ptr<Device> rayQuery = rayQueryDevice(why);
  if (!rayQuery) GTEST_SKIP() << why;
  Device bvh(makeDevice("bvh"));
  PassRegistry registry;
  registerAllPasses(registry);
  GraphDesc desc = GraphDesc::load(sourceDir() / "graphs/pt.json");
  for (const char* name : {"cornell-box", "sponza"}) {
    auto scene = providedScene(name);
    std::vector<float> images[2];
    Device* devices[2] = {&bvh, rayQuery.get()};
    for (int d = 0; d < 2; ++d) {
      GpuScene gpu(*devices[d], scene);
      ShaderLibrary shaders({sourceDir() / "passes"}, tempDir("tracing-cache") / "spirv");
      GraphOptions options;
      options.width = 48;
      options.height = 27;
      options.scene = &gpu;
      Graph graph(*devices[d], registry, shaders, desc, options);
      for (int f = 0; f < 2; ++f) graph.execute();
      images[d] = readTexture(*devices[d], graph.texture("trace.color"));
    }
    double sum[2] = {0, 0}, difference = 0;
    for (size_t i = 0; i < images[0].size(); ++i) {
      if (i % 4 == 3) continue;
      sum[0] += images[0][i];
      sum[1] += images[1][i];
      difference += std::abs(double(images[0][i]) - images[1][i]);
    }
    ASSERT_GT(sum[0], 0.0) << name;
    EXPECT_NEAR(sum[1] / sum[0], 1.0, 0.02) << name;
    EXPECT_LT(difference / sum[0], 0.02) << name;
  }
  expectNoValidationMessages(bvh);
  expectNoValidationMessages(*rayQuery);
}

}  // namespace
}  // namespace guidegraph::test
