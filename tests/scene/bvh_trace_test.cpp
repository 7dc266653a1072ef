// The GPU traversal (passes/common/scene_bvh.glsl, through traceScene and occluded) against the
// CPU brute force on sliver meshes: random rays, rays through the shared vertices and edges of
// a closed mesh and a fan, and grazing rays; with descriptors and with buffer addresses.

#include <algorithm>
#include <cmath>
#include <cstring>
#include <memory>
#include <random>
#include <vector>

#include "guidegraph/gpu_scene.h"
#include "harness.h"
#include "scene/test_util.h"
#include "test_common.h"

namespace guidegraph::test {
namespace {

// The smallest barycentric weight of a hit: near 0, the ray grazes the triangle's boundary,
// where GPU and CPU rounding may legitimately disagree on an open mesh.
float edgeWeight(const Hit& h) {
  return std::min({h.barycentrics.x, h.barycentrics.y, 1.0f - h.barycentrics.x - h.barycentrics.y});
}

class BvhTrace : public GraphTest, public ::testing::WithParamInterface<bool> {};

TEST_P(BvhTrace, GpuTraversalMatchesCpuBruteForce) {
  glm::vec3 sphereCentre(2.5f, 0.5f, 0.5f), fanCentre(-1.5f, 0.5f, 0.5f),
      fanNormal(0.3f, 1.0f, 0.4f);
  TestMesh mesh = sliverMesh(1500, 11);
  TestMesh sphere = sliverSphere(sphereCentre, 0.8f, 64, 5);
  TestMesh fan = sliverFan(fanCentre, fanNormal, 0.7f, 200);
  auto sphereFirst = static_cast<uint32_t>(mesh.indices.size() / 3);
  mesh.append(sphere);
  auto fanFirst = static_cast<uint32_t>(mesh.indices.size() / 3);
  mesh.append(fan);
  auto scene = std::make_shared<const Scene>(sceneOf(mesh));

  std::mt19937 rng(5);
  std::uniform_real_distribution<float> u01(0.0f, 1.0f);
  std::vector<Ray> rays = randomRays(*scene, 3000, 21);
  for (Ray& r : rays) {
    if (u01(rng) < 0.3f) r.tMax = 0.5f + 2.0f * u01(rng);  // shadow-ray segments
  }
  size_t mustHitFrom = rays.size();
  // Through the sphere's vertices and edges from inside it, and through the fan's centre
  // vertex and spokes from either side: a watertight traversal hits every one.
  auto vertex = [&](uint32_t t, uint32_t c) { return mesh.positions[mesh.indices[3 * t + c]]; };
  for (uint32_t t = sphereFirst; t < fanFirst; t += 3) {
    glm::vec3 origin = sphereCentre + 0.02f * glm::vec3(u01(rng), u01(rng), u01(rng));
    rays.push_back({origin, vertex(t, 0) - origin});
    rays.push_back({origin, glm::mix(vertex(t, 1), vertex(t, 2), u01(rng)) - origin});
  }
  glm::vec3 n = glm::normalize(fanNormal);
  for (uint32_t t = fanFirst; t < fanFirst + 200; ++t) {
    glm::vec3 origin = fanCentre + (t % 2 ? 1.0f : -1.0f) * 0.5f * n +
                       0.2f * glm::vec3(u01(rng) - 0.5f, u01(rng) - 0.5f, u01(rng) - 0.5f);
    glm::vec3 spoke = glm::mix(vertex(t, 0), vertex(t, 1), 0.05f + 0.9f * u01(rng));
    rays.push_back({origin, (t % 3 ? spoke : fanCentre) - origin});
  }
  size_t mustHitEnd = rays.size();
  // Grazing: in the fan's plane, and along the slivers' long edges.
  for (int i = 0; i < 200; ++i) {
    uint32_t t = fanFirst + uint32_t(i);
    rays.push_back({vertex(t, 1) + (vertex(t, 1) - fanCentre), fanCentre - vertex(t, 1)});
    uint32_t s = uint32_t(i) * 7;
    glm::vec3 along = vertex(s, 1) - vertex(s, 0);
    rays.push_back({vertex(s, 0) - 0.5f * along + glm::vec3(0, 0, 1e-6f), along});
  }

  GpuSceneOptions options;
  options.forceBufferAddresses = GetParam();
  GpuScene gpu(device, scene, options);
  std::vector<TracedRay> results = traceRays(device, *shaders, gpu, rays);

  size_t grazingDisagreements = 0, hits = 0;
  for (size_t i = 0; i < rays.size(); ++i) {
    const Ray& ray = rays[i];
    const TracedRay& r = results[i];
    std::optional<Hit> brute = bruteForceClosest(*scene, ray);
    bool gpuHit = r.triangle != TracedRay::kNoTriangle;
    bool mustHit = i >= mustHitFrom && i < mustHitEnd;
    if (mustHit) {
      ASSERT_TRUE(brute) << "ray " << i << ": the CPU test let a ray slip through";
      ASSERT_TRUE(gpuHit) << "ray " << i << ": the GPU traversal let a ray slip through";
      ASSERT_TRUE(r.occluded) << "ray " << i;
    }
    hits += gpuHit;
    if (gpuHit != brute.has_value()) {
      // Only a ray grazing an open mesh's boundary may come out differently.
      Hit h = brute ? *brute : Hit{r.t, r.barycentrics, r.triangle};
      ASSERT_LT(edgeWeight(h), 1e-4f)
          << "ray " << i << ": GPU " << gpuHit << ", CPU " << brute.has_value();
      ++grazingDisagreements;
      continue;
    }
    bool bruteAny = bruteForceAny(*scene, ray);
    if (r.occluded != bruteAny) {
      ++grazingDisagreements;
      EXPECT_LT(grazingDisagreements, 10u) << "ray " << i << ": any hit GPU " << r.occluded;
    }
    if (!brute) continue;
    float t = r.t;
    float tolerance = 1e-5f * std::max(1.0f, brute->t) * glm::length(ray.direction);
    EXPECT_NEAR(t, brute->t, tolerance) << "ray " << i;
    if (r.triangle == brute->triangleIndex) {
      EXPECT_NEAR(r.barycentrics.x, brute->barycentrics.x, 1e-4f) << "ray " << i;
      EXPECT_NEAR(r.barycentrics.y, brute->barycentrics.y, 1e-4f) << "ray " << i;
    }
  }
  EXPECT_GT(hits, rays.size() / 3);
  EXPECT_LT(grazingDisagreements, 10u);
}

INSTANTIATE_TEST_SUITE_P(Bindings, BvhTrace, ::testing::Values(false, true), [](const auto& info) {
  return std::string(info.param ? "BufferAddresses" : "Descriptors");
});

}  // namespace
}  // namespace guidegraph::test
