#version 460
// Carries the guiding state Γ from the previous frame's pixels to this frame's
// (reprojection.glsl says how).
#include "common/frame.glsl"
#include "common/guiding.glsl"

layout(local_size_x = 8, local_size_y = 8) in;

layout(binding = 0, rg32f) uniform readonly image2D mvec;
layout(binding = 1, rgba32f) uniform readonly image2D posW;
layout(binding = 2, rgba32f) uniform readonly image2D normW;
layout(binding = 3, rgba32f) uniform readonly image2D prevPosW;
layout(binding = 4, rgba32f) uniform readonly image2D prevNormW;
layout(binding = 5, rgba32f) uniform readonly GUIDING_IMAGE prevMoments;
layout(binding = 6, rgba32f) uniform readonly GUIDING_IMAGE prevState;
layout(binding = 7, rgba32f) uniform writeonly GUIDING_IMAGE moments;
layout(binding = 8, rgba32f) uniform writeonly GUIDING_IMAGE state;
layout(binding = 9, rgba16f) uniform readonly image2D specRough;

// Named as Reproject's parameters, which fill them; historyValid is the pass's.
layout(push_constant) uniform Constants {
  float depthThreshold;       // |plane distance| / view distance above which history is rejected
  float normalThreshold;      // cos of the largest normal change kept
  uint transformStatistics;   // 0: keep the old square coordinates (ablation)
  uint historyValid;          // 0 on the first frame and after a reset
  float viewThreshold;        // cos of the largest view change kept on glossy surfaces
  float glossyRoughness;      // surfaces below this roughness are view-dependent
  uint materialCut;           // 1: reject history of another material (normW.w, 0: unknown)
} pc;

void store(ivec2 pixel, GuidingState lobes[GUIDING_LOBES]) {
  for (int j = 0; j < GUIDING_LOBES; ++j) {
    imageStore(moments, GUIDING_TEXEL(pixel, j), lobes[j].moments);
    imageStore(state, GUIDING_TEXEL(pixel, j), lobes[j].extra);
  }
}

#include "Reproject/reprojection.glsl"

void main() {
  ivec2 pixel = ivec2(gl_GlobalInvocationID.xy);
  ivec2 size = ivec2(frameData.frameInfo.xy);
  if (any(greaterThanEqual(pixel, size))) return;
  GuidingState lobes[GUIDING_LOBES];
  ivec2 windowTexel;
  reprojectLobes(pixel, size, imageLoad(posW, pixel), lobes, windowTexel);
  store(pixel, lobes);
}
