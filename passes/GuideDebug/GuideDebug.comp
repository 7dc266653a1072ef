#version 460
// Per-pixel views of what the guide learned (docs/viewer.md): pi, epochs, the heaviest lobe's
// mean direction and spread, and the VPL radiance the training saw.
#include "GuideDebug/guide_debug.glsl"

layout(local_size_x = 8, local_size_y = 8) in;

layout(binding = 7, rgba8) uniform writeonly image2D weight;
layout(binding = 8, rgba8) uniform writeonly image2D epochs;
layout(binding = 9, rgba8) uniform writeonly image2D meanDirection;
layout(binding = 10, rgba8) uniform writeonly image2D spread;
layout(binding = 11, rgba32f) uniform writeonly image2D vplRadiance;

// A perceptually ordered ramp (dark blue, teal, yellow) for scalars in [0, 1].
vec3 ramp(float t) {
  t = clamp(t, 0.0, 1.0);
  vec3 a = vec3(0.07, 0.04, 0.33), b = vec3(0.13, 0.57, 0.55), c = vec3(0.99, 0.91, 0.14);
  return t < 0.5 ? mix(a, b, 2.0 * t) : mix(b, c, 2.0 * t - 1.0);
}

void main() {
  ivec2 pixel = ivec2(gl_GlobalInvocationID.xy);
  ivec2 size = ivec2(frameData.frameInfo.xy);
  if (any(greaterThanEqual(pixel, size))) return;
  uint index = uint(pixel.y) * uint(size.x) + uint(pixel.x);
  Vpl record = vpl.v[index];
  bool valid = (floatBitsToUint(record.radianceFlags.w) & VPL_VALID) != 0u;
  imageStore(vplRadiance, pixel, vec4(valid ? record.radianceFlags.rgb : vec3(0.0), 1.0));

  vec3 none = vec3(0.0);
  if (imageLoad(posW, pixel).w == 0.0) {  // background: no surface, no guide
    imageStore(weight, pixel, vec4(none, 1.0));
    imageStore(epochs, pixel, vec4(none, 1.0));
    imageStore(meanDirection, pixel, vec4(none, 1.0));
    imageStore(spread, pixel, vec4(none, 1.0));
    return;
  }
  GuidingState lobes[GUIDING_LOBES];
  float totalWeight = 0.0;
  for (int j = 0; j < GUIDING_LOBES; ++j) {
    lobes[j] = guidingStateAt(pixel, j);
    totalWeight += lobes[j].extra.y;
  }
  GuidingState s = lobes[heaviestLobe(lobes)];
  bool finite = guidingStateFinite(s);
  float lobeEpochs = finite ? s.extra.z : 0.0;
  // Untrained pixels (k < 1) sample the BRDF only: grey, whatever their initial pi.
  vec3 untrained = vec3(0.25);
  imageStore(weight, pixel, vec4(lobeEpochs >= 1.0 ? ramp(totalWeight) : untrained, 1.0));
  imageStore(epochs, pixel, vec4(ramp(lobeEpochs / max(pc.kMax, 1.0)), 1.0));

  GuidingLobe lobe = lobeOf(s);
  mat3 frame = hemisphereFrame(normalize(imageLoad(normW, pixel).xyz));
  vec3 meanWorld = frame * squareToHemisphereEqualArea(lobe.mean);
  imageStore(meanDirection, pixel,
             vec4(finite && lobeEpochs >= 1.0 ? 0.5 + 0.5 * meanWorld : untrained, 1.0));
  // Spread: the standard deviation along the lobe's wider axis, in the square (0.01 to 0.5 on
  // a log scale, so both tight and broad lobes read).
  vec3 c = lobe.covariance;
  float halfTrace = 0.5 * (c.x + c.z);
  float largest = halfTrace + sqrt(max(halfTrace * halfTrace - (c.x * c.z - c.y * c.y), 0.0));
  float spreadScale = log(max(sqrt(largest), 0.01) / 0.01) / log(50.0);
  imageStore(spread, pixel, vec4(finite && lobeEpochs >= 1.0 ? ramp(spreadScale) : untrained, 1.0));
}
