#include "ray_bench.h"

#include <cmath>
#include <cstring>

#include "guidegraph/error.h"
#include "guidegraph/resource.h"

namespace guidegraph::cli {
namespace {

VkPhysicalDeviceSubgroupProperties subgroupProperties(const Device& device) {
  VkPhysicalDeviceSubgroupProperties subgroup{
      VK_STRUCTURE_TYPE_PHYSICAL_DEVICE_SUBGROUP_PROPERTIES};
  VkPhysicalDeviceProperties2 properties{VK_STRUCTURE_TYPE_PHYSICAL_DEVICE_PROPERTIES_2};
  properties.pNext = &subgroup;
  vkGetPhysicalDeviceProperties2(device.physicalDevice(), &properties);
  return subgroup;
}

// Sums a pass's counters into a LaneUse over the pixels that traced (`traced`).
LaneUse laneUseOf(const std::vector<glm::uvec4>& counters, uint64_t traced, uint32_t subgroupSize) {
  glm::dvec4 sum(0.0);
  for (const glm::uvec4& c : counters) sum += glm::dvec4(c);
  LaneUse use;
  if (traced == 0) return use;
  use.nodeVisitsPerRay = sum.x / double(traced);
  use.triangleTestsPerRay = sum.y / double(traced);
  use.nodeLanesBusy = sum.z > 0 ? sum.x / (sum.z * subgroupSize) : 0.0;
  use.triangleLanesBusy = sum.w > 0 ? sum.y / (sum.w * subgroupSize) : 0.0;
  return use;
}

}  // namespace

RayBenchConstants rayBenchConstants(const Camera& c, uint32_t w, uint32_t h) {
  float tanHalf = std::tan(glm::radians(c.verticalFovDegrees) * 0.5f);
  glm::vec3 forward = glm::normalize(c.target - c.position);
  glm::vec3 right = glm::normalize(glm::cross(forward, c.up));
  glm::vec3 up = glm::cross(right, forward);
  return {glm::vec4(c.position, 0), glm::vec4(forward, 0),
          glm::vec4(right * tanHalf * float(w) / float(h), 0), glm::vec4(up * tanHalf, 0),
          glm::uvec4(w, h, 0, 0)};
}

glm::vec3 rayBenchCameraDirection(const RayBenchConstants& k, uint32_t x, uint32_t y) {
  glm::vec2 ndc = (glm::vec2(x, y) + 0.5f) / glm::vec2(k.sizeMode.x, k.sizeMode.y) * 2.0f - 1.0f;
  return glm::normalize(glm::vec3(k.forward) + ndc.x * glm::vec3(k.right) -
                        ndc.y * glm::vec3(k.up));
}

bool canMeasureLaneUse(const Device& device, const GpuScene& scene, std::string* why) {
  auto refuse = [&](const std::string& reason) {
    if (why) *why = reason;
    return false;
  };
  if (scene.usesRayQuery()) return refuse("the scene is traced with ray queries, not the BVH walk");
  VkPhysicalDeviceSubgroupProperties s = subgroupProperties(device);
  const VkSubgroupFeatureFlags needed = VK_SUBGROUP_FEATURE_BASIC_BIT |
                                        VK_SUBGROUP_FEATURE_VOTE_BIT |
                                        VK_SUBGROUP_FEATURE_ARITHMETIC_BIT;
  if ((s.supportedOperations & needed) != needed ||
      !(s.supportedStages & VK_SHADER_STAGE_COMPUTE_BIT))
    return refuse(device.name() + " lacks subgroup vote or arithmetic in compute shaders");
  return true;
}

RayLaneUse measureLaneUse(Device& device, ShaderLibrary& shaders, GpuScene& scene, uint32_t w,
                          uint32_t h) {
  std::string why;
  if (!canMeasureLaneUse(device, scene, &why)) throw Error("lane use: " + why);
  ShaderDefines defines = scene.defines();
  defines.insert_or_assign("BVH_LANE_COUNTERS", std::string("1"));
  ComputeProgram program(device, shaders, "common/bench/rays.comp", defines);
  const uint64_t pixels = uint64_t(w) * h;
  HostBuffer hits(device, pixels * 16, "bench hits");
  HostBuffer lanes(device, pixels * 16, "bench lane counters");
  RayBenchConstants constants = rayBenchConstants(scene.scene().camera, w, h);
  RayLaneUse result;
  result.subgroupSize = subgroupProperties(device).subgroupSize;
  for (uint32_t mode : {0u, 1u}) {
    std::memset(lanes.data(), 0, lanes.size());
    constants.sizeMode.z = mode;
    program.setConstants(constants);
    program.set("hits", hits.buffer());
    program.set("lanes", lanes.buffer());
    scene.bind(program);
    uint64_t origins = 0;
    if (mode == 1) {  // the incoherent rays start at the camera rays' hits
      const float* p = hits.view<float>().data();
      for (uint64_t i = 0; i < pixels; ++i) origins += p[4 * i + 3] == 1.0f;
    }
    device.submitAndWait([&](VkCommandBuffer cmd) { program.dispatch(cmd, w, h); });
    std::vector<glm::uvec4> counters = lanes.read<glm::uvec4>(pixels);
    if (mode == 0) {
      result.camera = laneUseOf(counters, pixels, result.subgroupSize);
      result.cameraCounters = std::move(counters);
    } else {
      result.incoherent = laneUseOf(counters, origins, result.subgroupSize);
    }
  }
  return result;
}

}  // namespace guidegraph::cli
