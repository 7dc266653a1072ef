#version 460
// Per-pixel squared and relative squared errors, non-finite pixels, and the first byte of
// the reference luminance histogram (plus its extremes) for the HDR exposure range.
#include "error_measure.glsl"

layout(local_size_x = 16, local_size_y = 16) in;
layout(binding = 2, REFERENCE_FORMAT) uniform readonly image2D reference;
layout(binding = 3, TEST_FORMAT) uniform readonly image2D test;
METRICS_BUFFER(, 0);
SCRATCH_BUFFER(, 1);

layout(push_constant) uniform Constants {
  uint width;
  uint height;
  float relMseEpsilon;
} pc;

shared uint bins[256];
shared uint groupMaxKey, groupMinPositiveKey;

void main() {
  uint local = gl_LocalInvocationIndex;
  bins[local] = 0u;
  if (local == 0u) {
    groupMaxKey = 0u;
    groupMinPositiveKey = 0xffffffffu;
  }
  barrier();

  ivec2 p = ivec2(gl_GlobalInvocationID.xy);
  if (p.x < int(pc.width) && p.y < int(pc.height)) {
    vec3 r = imageLoad(reference, p).rgb;
    vec3 t = imageLoad(test, p).rgb;
    uint index = uint(p.y) * pc.width + uint(p.x);
    float se = -1.0, relSe = -1.0;  // -1 marks a non-finite pixel for the host and the map
    if (allFinite(r) && allFinite(t)) {
      vec3 d = t - r;
      se = dot(d * d, vec3(1.0 / 3.0));
      // relMSE = mean over channels of (t - r)^2 / (r^2 + epsilon).
      relSe = dot(d * d / (r * r + pc.relMseEpsilon), vec3(1.0 / 3.0));
    } else {
      atomicAdd(metrics.header.nonFinitePixels, 1u);
    }
    metrics.pixels[4u * index + 0u] = se;
    metrics.pixels[4u * index + 1u] = relSe;

    float y = referenceLuminance(r);
    uint key = floatToOrderedKey(y);
    atomicAdd(bins[key >> 24u], 1u);
    atomicMax(groupMaxKey, key);
    if (y > 0.0) atomicMin(groupMinPositiveKey, key);
  }
  barrier();
  // One global atomic per workgroup and bin: global atomics are the slow ones.
  if (bins[local] != 0u) atomicAdd(scratch.histogram[local], bins[local]);
  if (local == 0u) {
    atomicMax(scratch.maxKey, groupMaxKey);
    atomicMin(scratch.minPositiveKey, groupMinPositiveKey);
  }
}
