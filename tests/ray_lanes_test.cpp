// The bench's lane counts of the BVH walk (samples/cli/ray_bench.h, BVH_LANE_COUNTERS in
// passes/common/scene_bvh.glsl): each camera ray's node visits and triangle tests against the
// CPU reference walk, and each subgroup's lockstep totals against the CPU walks of its rays
// replayed side by side, step for step.
#include <algorithm>
#include <map>

#include "guidegraph/bvh.h"
#include "guidegraph/gpu_scene.h"
#include "ray_bench.h"
#include "test_common.h"

namespace guidegraph::test {
namespace {

// A subgroup's cost when its lanes take their walks' steps in lockstep: a step at which any
// lane visits a node, and at each step the most triangles any lane tests.
glm::uvec2 lockstepCost(const std::vector<const TraversalCounts*>& lanes) {
  glm::uvec2 cost(0u);
  size_t longest = 0;
  for (const TraversalCounts* lane : lanes) longest = std::max(longest, lane->steps.size());
  for (size_t step = 0; step < longest; ++step) {
    bool node = false;
    uint32_t triangles = 0;
    for (const TraversalCounts* lane : lanes) {
      if (step >= lane->steps.size()) continue;
      node = node || lane->steps[step] == 0;
      triangles = std::max(triangles, lane->steps[step]);
    }
    cost += glm::uvec2(node ? 1u : 0u, triangles);
  }
  return cost;
}

class RayLanes : public GraphTest, public ::testing::WithParamInterface<const char*> {};

TEST_P(RayLanes, CountsMatchTheCpuWalkInLockstep) {
  auto scene = providedScene(GetParam());
  GpuScene gpu(device, scene);
  std::string why;
  if (!cli::canMeasureLaneUse(device, gpu, &why)) GTEST_SKIP() << why;
  // Not a multiple of the 8x8 workgroup, so some subgroups are only partly in the image.
  const uint32_t width = 44, height = 27;
  cli::RayLaneUse use = cli::measureLaneUse(device, *shaders, gpu, width, height);
  ASSERT_EQ(use.cameraCounters.size(), size_t(width) * height);
  ASSERT_GT(use.subgroupSize, 0u);
  ASSERT_EQ(64u % use.subgroupSize, 0u) << "subgroups that straddle workgroups";

  cli::RayBenchConstants constants = cli::rayBenchConstants(scene->camera, width, height);
  std::vector<TraversalCounts> walks(size_t(width) * height);
  // Lavapipe's subgroups: consecutive local invocation indices (x + 8 y in a workgroup).
  std::map<std::pair<uint32_t, uint32_t>, std::vector<uint32_t>> subgroups;
  size_t sameWalks = 0;
  for (uint32_t y = 0; y < height; ++y) {
    for (uint32_t x = 0; x < width; ++x) {
      uint32_t i = y * width + x;
      Ray ray{glm::vec3(constants.origin), cli::rayBenchCameraDirection(constants, x, y)};
      intersectClosest(gpu.bvh(), ray, &walks[i]);
      const glm::uvec4& gpuCounts = use.cameraCounters[i];
      sameWalks += gpuCounts.x == walks[i].nodeVisits() && gpuCounts.y == walks[i].triangleTests();
      uint32_t workgroup = (y / 8) * ((width + 7) / 8) + x / 8;
      subgroups[{workgroup, ((y % 8) * 8 + x % 8) / use.subgroupSize}].push_back(i);
    }
  }
  // The two walks round alike but for the odd ray through a box's edge.
  EXPECT_GE(double(sameWalks), 0.99 * width * height) << sameWalks << " of " << width * height;

  size_t sameCosts = 0;
  for (const auto& [key, pixels] : subgroups) {
    std::vector<const TraversalCounts*> lanes;
    glm::uvec2 reported(0u);
    int reporters = 0;
    for (uint32_t i : pixels) {
      lanes.push_back(&walks[i]);
      glm::uvec2 cost(use.cameraCounters[i].z, use.cameraCounters[i].w);
      if (cost != glm::uvec2(0u)) {
        reported = cost;
        ++reporters;
      }
    }
    EXPECT_EQ(reporters, 1) << "subgroup " << key.first << "/" << key.second;
    sameCosts += reported == lockstepCost(lanes);
  }
  EXPECT_GE(double(sameCosts), 0.97 * double(subgroups.size()))
      << sameCosts << " of " << subgroups.size();

  for (const cli::LaneUse& pass : {use.camera, use.incoherent}) {
    EXPECT_GT(pass.nodeVisitsPerRay, 0.0);
    EXPECT_GT(pass.nodeLanesBusy, 0.0);
    EXPECT_LE(pass.nodeLanesBusy, 1.0);
    EXPECT_GT(pass.triangleLanesBusy, 0.0);
    EXPECT_LE(pass.triangleLanesBusy, 1.0);
  }
}

INSTANTIATE_TEST_SUITE_P(ProvidedScenes, RayLanes, ::testing::Values("cornell-box", "shaderball"));

}  // namespace
}  // namespace guidegraph::test
