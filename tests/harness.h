// Runs GLSL library functions directly: host-visible storage buffers the test fills and reads
// through a mapping, and one-dispatch submissions of small compute harnesses
// (tests/shaders/harness/).
#pragma once

#include <vulkan/vulkan.h>

#include <cstdint>
#include <cstring>
#include <span>
#include <string>
#include <vector>

#include "guidegraph/bvh.h"
#include "guidegraph/device.h"
#include "guidegraph/gpu_scene.h"
#include "guidegraph/resource.h"
#include "guidegraph/shader.h"

namespace guidegraph::test {

// HostBuffer (guidegraph/resource.h) holds what harnesses read and write.

// Starts a frame (so the program's descriptor pools recycle), dispatches `program` over the
// given threads, waits, and makes the shader's writes visible to the host.
void dispatchAndWait(Device& device, ComputeProgram& program, uint32_t threadsX,
                     uint32_t threadsY = 1, uint32_t threadsZ = 1);

// What tests/shaders/harness/trace_rays.comp finds for one ray: its closest hit (triangle
// kNoTriangle on a miss) and, separately, the any-hit (shadow-ray) answer.
struct TracedRay {
  static constexpr uint32_t kNoTriangle = 0xffffffffu;
  float t = 0.0f;
  glm::vec2 barycentrics{0.0f};
  uint32_t triangle = kNoTriangle;
  bool occluded = false;
};

// Traces each ray (origin, direction, tMax) through `scene` with traceScene and occluded,
// however the scene's device traces (the BVH walk or ray queries).
std::vector<TracedRay> traceRays(Device& device, ShaderLibrary& shaders, GpuScene& scene,
                                 std::span<const Ray> rays);

}  // namespace guidegraph::test
