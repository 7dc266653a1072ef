#include "ray_bench.h"

#include <cmath>
#include <cstring>
#include <functional>

#include "commands.h"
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

// GPU time of the commands `record` writes, from two timestamps.
double gpuMs(Device& device, const std::function<void(VkCommandBuffer)>& record) {
  VkQueryPoolCreateInfo info{VK_STRUCTURE_TYPE_QUERY_POOL_CREATE_INFO};
  info.queryType = VK_QUERY_TYPE_TIMESTAMP;
  info.queryCount = 2;
  VkQueryPool pool = VK_NULL_HANDLE;
  vkCheck(vkCreateQueryPool(device.handle(), &info, nullptr, &pool), "vkCreateQueryPool");
  device.beginFrame();
  device.submitAndWait([&](VkCommandBuffer cmd) {
    vkCmdResetQueryPool(cmd, pool, 0, 2);
    vkCmdWriteTimestamp2(cmd, VK_PIPELINE_STAGE_2_ALL_COMMANDS_BIT, pool, 0);
    record(cmd);
    vkCmdWriteTimestamp2(cmd, VK_PIPELINE_STAGE_2_ALL_COMMANDS_BIT, pool, 1);
  });
  uint64_t stamps[2] = {};
  vkGetQueryPoolResults(device.handle(), pool, 0, 2, sizeof stamps, stamps, sizeof(uint64_t),
                        VK_QUERY_RESULT_64_BIT | VK_QUERY_RESULT_WAIT_BIT);
  vkDestroyQueryPool(device.handle(), pool, nullptr);
  return double(stamps[1] - stamps[0]) * device.timestampPeriodNs() * 1e-6;
}

// The camera rays that hit something (rays.comp's hits, w = 1): the incoherent rays' origins.
uint64_t cameraHits(HostBuffer& hits, uint64_t pixels) {
  const float* p = hits.view<float>().data();
  uint64_t count = 0;
  for (uint64_t i = 0; i < pixels; ++i) count += p[4 * i + 3] == 1.0f;
  return count;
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

RayRates measureRays(Device& device, ShaderLibrary& shaders, GpuScene& scene, uint32_t w,
                     uint32_t h, int repeats) {
  ComputeProgram program(device, shaders, "common/bench/rays.comp", scene.defines());
  HostBuffer hits(device, uint64_t(w) * h * 16);
  RayBenchConstants constants = rayBenchConstants(scene.scene().camera, w, h);
  std::vector<double> camera, incoherent;
  uint64_t origins = 0;
  for (int r = 0; r < repeats + 1; ++r) {  // the first run warms up (shader JIT, caches)
    constants.sizeMode.z = 0;
    program.setConstants(constants);
    program.set("hits", hits.buffer());
    scene.bind(program);
    double ms = gpuMs(device, [&](VkCommandBuffer cmd) { program.dispatch(cmd, w, h); });
    origins = cameraHits(hits, uint64_t(w) * h);
    constants.sizeMode.z = 1;
    constants.sizeMode.w = uint32_t(r);
    program.setConstants(constants);
    double msIncoherent = gpuMs(device, [&](VkCommandBuffer cmd) { program.dispatch(cmd, w, h); });
    if (r == 0) continue;
    camera.push_back(ms);
    incoherent.push_back(msIncoherent);
  }
  return {double(w) * h / (median(camera) * 1e-3), double(origins) / (median(incoherent) * 1e-3)};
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
    // The incoherent rays start at the camera rays' hits.
    uint64_t origins = mode == 1 ? cameraHits(hits, pixels) : 0;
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
