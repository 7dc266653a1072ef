// What GuideDebug's two shaders share: the pixel's Γ and its shading frame, read as the trace
// and the training read them.
#ifndef GUIDEGRAPH_GUIDE_DEBUG_GLSL
#define GUIDEGRAPH_GUIDE_DEBUG_GLSL

#include "common/brdf.glsl"
#include "common/frame.glsl"
#include "common/guiding.glsl"
#include "common/vpl.glsl"

layout(binding = 0, rgba32f) uniform readonly image2D posW;
layout(binding = 1, rgba32f) uniform readonly image2D normW;
layout(binding = 2, rgba16f) uniform readonly image2D baseColor;
layout(binding = 3, rgba16f) uniform readonly image2D specRough;
layout(binding = 4, rgba32f) uniform readonly GUIDING_IMAGE moments;
layout(binding = 5, rgba32f) uniform readonly GUIDING_IMAGE state;
layout(binding = 6, std430) readonly buffer Vpls { Vpl v[]; } vpl;

// Named as GuideDebug's parameters, which fill them.
layout(push_constant) uniform Constants {
  int probeX, probeY;  // the inspected pixel (GuideProbe.comp); outside the frame: none
  float kMax;          // the epochs shown as full scale
} pc;

GuidingState guidingStateAt(ivec2 pixel, int lobe) {
  return GuidingState(imageLoad(moments, GUIDING_TEXEL(pixel, lobe)),
                      imageLoad(state, GUIDING_TEXEL(pixel, lobe)));
}

BrdfParams brdfAt(ivec2 pixel) {
  vec4 bm = imageLoad(baseColor, pixel);
  vec4 sr = imageLoad(specRough, pixel);
  BrdfParams m;
  m.baseColor = bm.rgb;
  m.metallic = bm.a;
  m.specular = sr.x;
  m.roughness = sr.y;
  return m;
}

// The lobe a reader would call "the" lobe: the heaviest.
int heaviestLobe(GuidingState lobes[GUIDING_LOBES]) {
  int best = 0;
  float bestWeight = -1.0;
  for (int j = 0; j < GUIDING_LOBES; ++j) {
    float w = lobes[j].extra.y;
    if (w > bestWeight) best = j, bestWeight = w;
  }
  return best;
}

#endif
