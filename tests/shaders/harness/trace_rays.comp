#version 460
// traceScene and occluded for given rays, so that tests compare the GPU traversal with the
// CPU reference: one ray per thread, closest hit (t, barycentrics, triangle) and any hit.
#include "common/scene.glsl"

layout(local_size_x = 64) in;
struct TraceRay {
  vec4 originTMax;    // xyz origin, w tMax
  vec4 direction;
};
layout(binding = 0, std430) readonly buffer Rays { TraceRay r[]; } rays;
// Two entries per ray: (t, barycentric 1, barycentric 2, triangle) as bits, then (any hit, ..).
layout(binding = 1, std430) writeonly buffer Results { uvec4 r[]; } results;
layout(push_constant) uniform Constants { uint count; } pc;

void main() {
  uint i = gl_GlobalInvocationID.x;
  if (i >= pc.count) return;
  TraceRay ray = rays.r[i];
  Hit hit;
  bool found = traceScene(ray.originTMax.xyz, ray.direction.xyz, ray.originTMax.w, false, hit);
  results.r[2 * i] = found ? uvec4(floatBitsToUint(hit.t), floatBitsToUint(hit.barycentrics.x),
                                   floatBitsToUint(hit.barycentrics.y), hit.triangle)
                           : uvec4(0u, 0u, 0u, 0xffffffffu);
  bool any = occluded(ray.originTMax.xyz, ray.direction.xyz, ray.originTMax.w);
  results.r[2 * i + 1] = uvec4(any ? 1u : 0u, 0u, 0u, 0u);
}
