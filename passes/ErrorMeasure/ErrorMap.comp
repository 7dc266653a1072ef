#version 460
// The error map: the chosen metric's per-pixel error through the magma colour map.
#include "error_measure.glsl"

layout(local_size_x = 8, local_size_y = 8) in;
METRICS_BUFFER(readonly, 0);
// 256 colours, display-encoded (a buffer: a large constant array is slow on lavapipe).
layout(binding = 2, std430) readonly buffer Magma { vec4 colors[256]; } magma;
layout(binding = 1, rgba8) uniform writeonly image2D errorMap;

layout(push_constant) uniform Constants {
  uint width;
  uint height;
  uint metric;          // index in ErrorMeasure's choices: flip, hdrflip, relmse, mse
  float errorMapScale;  // applied to mse and relmse before clamping to [0, 1]
} pc;

// Each metric's slot in a pixel's four metrics (squared error, relative squared error,
// LDR-FLIP, HDR-FLIP), by the metric's index among ErrorMeasure's choices.
const uint kMetricSlot[4] = uint[](2u, 3u, 1u, 0u);

// v in [0, 1] to the nearest of the 256 entries, as the reference rounds.
uint magmaIndex(float v) { return uint(clamp(v, 0.0, 1.0) * 255.0 + 0.5); }

void main() {
  ivec2 p = ivec2(gl_GlobalInvocationID.xy);
  if (p.x >= int(pc.width) || p.y >= int(pc.height)) return;
  uint slot = kMetricSlot[pc.metric];
  float v = metrics.pixels[4u * (uint(p.y) * pc.width + uint(p.x)) + slot];
  // Squared errors are -1 where an input is not finite: show those as maximal.
  v = v < 0.0 ? 1.0 : slot < 2u ? v * pc.errorMapScale : v;
  imageStore(errorMap, p, vec4(magma.colors[magmaIndex(v)].rgb, 1.0));
}
