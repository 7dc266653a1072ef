#version 460
// SVGF stage 1: packs linear depth, its screen-space derivative and the shading normal into
// one texel, so every later tap costs one load. Pixels without a finite surface get zeros.
#include "SVGF/svgf_common.glsl"

layout(local_size_x = 8, local_size_y = 8) in;
layout(binding = 0, rg32f) uniform readonly image2D linearZ;
layout(binding = 1, rgba32f) uniform readonly image2D normW;
layout(binding = 2, rgba32f) uniform writeonly image2D packedOut;

void main() {
  ivec2 p = ivec2(gl_GlobalInvocationID.xy);
  if (any(greaterThanEqual(p, imageSize(packedOut)))) return;
  vec2 z = imageLoad(linearZ, p).xy;
  vec3 n = imageLoad(normW, p).xyz;
  bool valid = isFiniteFloat(z.x) && z.x > 0.0 && isFiniteVec(n) && dot(n, n) > 1e-12;
  float dz = isFiniteFloat(z.y) ? abs(z.y) : 0.0;
  imageStore(packedOut, p, valid ? vec4(z.x, dz, svgfEncodeNormal(normalize(n))) : vec4(0.0));
}
