#version 460
// traceScene for given rays, whichever way the scene is traced (the BVH walk, or ray queries
// with SCENE_RAY_QUERY): one ray per thread, closest hit or any hit.
#include "common/scene.glsl"

layout(local_size_x = 64) in;
layout(binding = 0, std430) readonly buffer Rays { vec4 r[]; } rays;  // origin, tMax; direction, anyHit
layout(binding = 1, std430) writeonly buffer Hits { vec4 h[]; } hits;  // t, b1, b2, triangle (-1: none)
layout(push_constant) uniform Constants { uint count; } pc;

void main() {
  uint i = gl_GlobalInvocationID.x;
  if (i >= pc.count) return;
  vec4 origin = rays.r[2 * i], direction = rays.r[2 * i + 1];
  Hit hit;
  bool found = traceScene(origin.xyz, direction.xyz, origin.w, direction.w != 0.0, hit);
  hits.h[i] = found ? vec4(hit.t, hit.barycentrics, float(hit.triangle)) : vec4(0.0, 0.0, 0.0, -1.0);
}
