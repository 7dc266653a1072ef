#version 460
// Ray throughput for `guidegraph bench`: mode 0 traces one camera ray per pixel and stores
// the hit; mode 1 traces one uniformly random (incoherent) ray from each stored hit. With
// BVH_LANE_COUNTERS (the BVH walk only), each pixel also gets its walk's counters, and one
// lane of each subgroup its subgroup's (common/scene_bvh.glsl).
#ifdef BVH_LANE_COUNTERS
#extension GL_KHR_shader_subgroup_basic : require
#extension GL_KHR_shader_subgroup_vote : require
#extension GL_KHR_shader_subgroup_arithmetic : require
#endif
#include "common/random.glsl"
#include "common/scene.glsl"

layout(local_size_x = 8, local_size_y = 8) in;
layout(binding = 0, std430) buffer Hits { vec4 p[]; } hits;  // xyz hit point, w = 1 if hit
#ifdef BVH_LANE_COUNTERS
// Per pixel: its node visits and triangle tests, then (on one lane per subgroup, else 0) the
// subgroup's node steps and triangle tests. Pixels that trace nothing keep what the host wrote.
layout(binding = 1, std430) writeonly buffer Lanes { uvec4 c[]; } lanes;
#endif

layout(push_constant) uniform Constants {
  vec4 origin;
  vec4 forward;
  vec4 right;  // scaled by aspect x tan(fov / 2)
  vec4 up;     // scaled by tan(fov / 2)
  uvec4 sizeMode;  // width, height, mode, seed
} pc;

void main() {
  uvec2 pixel = gl_GlobalInvocationID.xy;
  if (any(greaterThanEqual(pixel, pc.sizeMode.xy))) return;
  uint index = pixel.y * pc.sizeMode.x + pixel.x;
  Hit hit;
  if (pc.sizeMode.z == 0u) {
    vec2 ndc = (vec2(pixel) + 0.5) / vec2(pc.sizeMode.xy) * 2.0 - 1.0;
    vec3 dir = normalize(pc.forward.xyz + ndc.x * pc.right.xyz - ndc.y * pc.up.xyz);
    bool found = traceScene(pc.origin.xyz, dir, kInfinity, false, hit);
    hits.p[index] = found ? vec4(pc.origin.xyz + dir * hit.t, 1.0) : vec4(0.0);
  } else {
    vec4 p = hits.p[index];
    if (p.w == 0.0) return;
    Rng rng = rngInit(pixel, 0u, pc.sizeMode.w);
    float z = 1.0 - 2.0 * rngNext(rng), phi = TWO_PI * rngNext(rng);
    float r = sqrt(max(0.0, 1.0 - z * z));
    vec3 dir = vec3(r * cos(phi), r * sin(phi), z);
    bool found = traceScene(p.xyz + dir * 1e-3, dir, kInfinity, false, hit);
    hits.p[index].w = found ? 1.0 : 0.5;  // keeps the trace from being optimised away
  }
#ifdef BVH_LANE_COUNTERS
  uvec2 subgroupSteps = uvec2(subgroupMax(bvhLaneCounters.z), subgroupMax(bvhLaneCounters.w));
  lanes.c[index] = uvec4(bvhLaneCounters.xy, subgroupElect() ? subgroupSteps : uvec2(0u));
#endif
}
