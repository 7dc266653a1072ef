#version 460
#include "common/random.glsl"

layout(local_size_x = 8, local_size_y = 8) in;
layout(binding = 0, rgba32f) uniform writeonly image2D color;

// Named as TestPattern's parameters, which fill them; frame and seed come from the frame.
layout(push_constant) uniform Constants {
  uint pattern;  // the schema's choice index: 0 gradient, 1 noise, 2 checker
  uint frame;
  uint seed;
  float amplitude;
  float intensity;
} pc;

void main() {
  ivec2 size = imageSize(color);
  ivec2 p = ivec2(gl_GlobalInvocationID.xy);
  if (any(greaterThanEqual(p, size))) return;
  vec2 uv = (vec2(p) + 0.5) / vec2(size);
  vec3 rgb = vec3(uv.x, uv.y, 1.0 - 0.5 * (uv.x + uv.y));
  if (pc.pattern == 1u) {
    Rng rng = rngInit(uvec2(p), pc.frame, pc.seed);
    vec3 noise = vec3(rngNext(rng), rngNext(rng), rngNext(rng)) * 2.0 - 1.0;
    rgb += pc.amplitude * noise;
  } else if (pc.pattern == 2u) {
    rgb = vec3(((p.x / 8) + (p.y / 8)) % 2 == 0 ? 1.0 : 0.1);
  }
  imageStore(color, p, vec4(rgb * pc.intensity, 1.0));
}
