#include "harness.h"

#include <algorithm>
#include <bit>

namespace guidegraph::test {

void dispatchAndWait(Device& device, ComputeProgram& program, uint32_t threadsX, uint32_t threadsY,
                     uint32_t threadsZ) {
  device.beginFrame();
  device.submitAndWait([&](VkCommandBuffer cmd) {
    program.dispatch(cmd, threadsX, threadsY, threadsZ);
    VkMemoryBarrier2 toHost{VK_STRUCTURE_TYPE_MEMORY_BARRIER_2};
    toHost.srcStageMask = VK_PIPELINE_STAGE_2_COMPUTE_SHADER_BIT;
    toHost.srcAccessMask = VK_ACCESS_2_SHADER_STORAGE_WRITE_BIT;
    toHost.dstStageMask = VK_PIPELINE_STAGE_2_HOST_BIT;
    toHost.dstAccessMask = VK_ACCESS_2_HOST_READ_BIT;
    VkDependencyInfo dependency{VK_STRUCTURE_TYPE_DEPENDENCY_INFO};
    dependency.memoryBarrierCount = 1;
    dependency.pMemoryBarriers = &toHost;
    vkCmdPipelineBarrier2(cmd, &dependency);
  });
}

std::vector<TracedRay> traceRays(Device& device, ShaderLibrary& shaders, GpuScene& scene,
                                 std::span<const Ray> rays) {
  ComputeProgram program(device, shaders, "harness/trace_rays.comp", scene.defines());
  scene.bind(program);
  std::vector<glm::vec4> input;  // per ray: origin and tMax, then the direction
  for (const Ray& r : rays) {
    input.push_back(glm::vec4(r.origin, r.tMax));
    input.push_back(glm::vec4(r.direction, 0.0f));
  }
  auto count = uint32_t(rays.size());
  HostBuffer in(device, input.size() * sizeof(glm::vec4)),
      out(device, uint64_t(count) * 2 * sizeof(glm::uvec4));
  in.write(std::span<const glm::vec4>(input));
  program.set("rays", in.buffer());
  program.set("results", out.buffer());
  program.setConstant("count", count);
  dispatchAndWait(device, program, count);
  // Two entries per ray: (t, b1, b2) as bits and the triangle, then the any-hit answer.
  std::vector<glm::uvec4> raw = out.read<glm::uvec4>(size_t(count) * 2);
  std::vector<TracedRay> traced(count);
  for (uint32_t i = 0; i < count; ++i) {
    const glm::uvec4& hit = raw[2 * i];
    traced[i] = {std::bit_cast<float>(hit.x),
                 {std::bit_cast<float>(hit.y), std::bit_cast<float>(hit.z)},
                 hit.w,
                 raw[2 * i + 1].x != 0u};
  }
  return traced;
}

}  // namespace guidegraph::test
