// The ray-throughput shader of `guidegraph bench` (passes/common/bench/rays.comp): its camera
// rays, their rates, and how busy its BVH walk keeps the device's SIMD lanes. Lanes of a subgroup
// run in lockstep, so a walk costs its subgroup as much as its slowest lane's; the busy fractions
// say how much of a per-ray tracer's speed (Embree's, Mitsuba's) that leaves on the table.
#pragma once

#include <cstdint>
#include <glm/glm.hpp>
#include <string>
#include <vector>

#include "guidegraph/camera.h"
#include "guidegraph/device.h"
#include "guidegraph/gpu_scene.h"
#include "guidegraph/shader.h"

namespace guidegraph::cli {

// rays.comp's push constants: the camera, and which rays to trace.
struct RayBenchConstants {
  glm::vec4 origin, forward, right, up;  // right and up scaled by the image plane's half extents
  glm::uvec4 sizeMode;                   // width, height, mode (0 camera, 1 incoherent), seed
};
RayBenchConstants rayBenchConstants(const Camera& camera, uint32_t width, uint32_t height);
// The camera ray through a pixel's centre, as rays.comp computes it.
glm::vec3 rayBenchCameraDirection(const RayBenchConstants& constants, uint32_t x, uint32_t y);

// Rays per second of the two batches, the medians of `repeats` timed runs after one warm-up.
struct RayRates {
  double cameraRaysPerSecond = 0, incoherentRaysPerSecond = 0;
};
RayRates measureRays(Device& device, ShaderLibrary& shaders, GpuScene& scene, uint32_t width,
                     uint32_t height, int repeats);

struct LaneUse {
  double nodeVisitsPerRay = 0, triangleTestsPerRay = 0;  // a ray's own work, mean over rays
  // A ray's own steps over the lane-steps its subgroup spent (subgroup size x the steps any
  // lane took), for node visits and triangle tests: 1 when every lane always has work.
  double nodeLanesBusy = 0, triangleLanesBusy = 0;
};
struct RayLaneUse {
  uint32_t subgroupSize = 0;
  LaneUse camera, incoherent;
  // Per pixel of the camera rays: its node visits and triangle tests, then its subgroup's
  // steps on one lane of each subgroup (0 on the others).
  std::vector<glm::uvec4> cameraCounters;
};

// Whether measureLaneUse can run here: the BVH walk (not ray queries) and subgroup vote and
// arithmetic in compute shaders; else false and why.
bool canMeasureLaneUse(const Device& device, const GpuScene& scene, std::string* why);
// One camera ray per pixel, then one uniformly random ray from each hit (bench's rays).
RayLaneUse measureLaneUse(Device& device, ShaderLibrary& shaders, GpuScene& scene, uint32_t width,
                          uint32_t height);

}  // namespace guidegraph::cli
