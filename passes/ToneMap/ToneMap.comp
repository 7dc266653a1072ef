#version 460
#include "common/color.glsl"
#include "tonemap.glsl"

layout(local_size_x = 8, local_size_y = 8) in;
layout(binding = 0, INPUT_FORMAT) uniform readonly image2D input_;
layout(binding = 1, rgba8) uniform writeonly image2D output_;

// Named as ToneMap's parameters, which fill them (ShaderProgram::setConstants).
layout(push_constant) uniform Constants {
  float exposure;  // stops
  float whitePoint;
  uint operator;  // the index of the schema's choice: linear, reinhard, aces, hable
  uint srgb;
} pc;

void main() {
  ivec2 p = ivec2(gl_GlobalInvocationID.xy);
  if (any(greaterThanEqual(p, imageSize(output_)))) return;
  vec3 hdr = imageLoad(input_, p).rgb * exp2(pc.exposure);
  // NaN or negative input must not turn into garbage on screen.
  hdr = max(mix(hdr, vec3(0.0), isnan(hdr)), vec3(0.0));
  vec3 ldr;
  if (pc.operator == 0u) ldr = clamp(hdr, 0.0, 1.0);
  else if (pc.operator == 1u) ldr = tonemapReinhard(hdr);
  else if (pc.operator == 2u) ldr = tonemapAces(hdr);
  else ldr = clamp(tonemapHable(hdr, pc.whitePoint), 0.0, 1.0);
  if (pc.srgb != 0u) ldr = linearToSrgb(ldr);
  imageStore(output_, p, vec4(ldr, 1.0));
}
