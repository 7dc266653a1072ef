#version 460
// SVGF stage 3: variance. Pixels with at least 4 frames of history keep the temporal estimate
// (second moment minus squared mean, from the reprojection stage). Younger pixels estimate it
// spatially: the moments of a 7x7 neighbourhood, weighted by the depth, normal and luminance
// edge-stopping functions, so disocclusions still get a usable variance. Colour passes
// through unchanged. FEEDBACK: also writes the colour history (feedbackTap 0).
#include "SVGF/svgf_common.glsl"

layout(local_size_x = 8, local_size_y = 8) in;
layout(binding = 0, rgba32f) uniform readonly image2D diffuseIn;
layout(binding = 1, rgba32f) uniform readonly image2D specularIn;
layout(binding = 2, rgba32f) uniform readonly image2D moments;
layout(binding = 3, r32f) uniform readonly image2D historyLength;
layout(binding = 4, rgba32f) uniform readonly image2D surface;
layout(binding = 5, rgba32f) uniform writeonly image2D diffuseOut;
layout(binding = 6, rgba32f) uniform writeonly image2D specularOut;
#ifdef FEEDBACK
layout(binding = 7, rgba32f) uniform writeonly image2D historyDiffuse;
layout(binding = 8, rgba32f) uniform writeonly image2D historySpecular;
#endif

layout(push_constant) uniform Constants {
  float phiColor;
  float phiNormal;
  float phiDepth;
  float minHistory;  // 4: below it the variance is estimated spatially
} pc;

void store(ivec2 p, vec4 d, vec4 s) {
  imageStore(diffuseOut, p, d);
  imageStore(specularOut, p, s);
#ifdef FEEDBACK
  imageStore(historyDiffuse, p, d);
  imageStore(historySpecular, p, s);
#endif
}

void main() {
  ivec2 p = ivec2(gl_GlobalInvocationID.xy);
  ivec2 size = imageSize(diffuseOut);
  if (any(greaterThanEqual(p, size))) return;
  vec4 d = imageLoad(diffuseIn, p);
  vec4 s = imageLoad(specularIn, p);
  vec4 packedP = imageLoad(surface, p);
  float len = imageLoad(historyLength, p).x;
  if (!svgfValid(packedP) || len >= pc.minHistory) {
    store(p, d, s);
    return;
  }
  SvgfSurface sp = svgfUnpack(packedP);
  float ld = luminance(d.rgb), ls = luminance(s.rgb);
  float phiL = max(pc.phiColor, 1e-10);
  vec2 md = vec2(0.0), ms = vec2(0.0);
  float wd = 0.0, ws = 0.0;
  for (int y = -3; y <= 3; ++y) {
    for (int x = -3; x <= 3; ++x) {
      ivec2 q = p + ivec2(x, y);
      if (any(lessThan(q, ivec2(0))) || any(greaterThanEqual(q, size))) continue;
      bool centre = x == 0 && y == 0;
      vec4 packedQ = imageLoad(surface, q);
      // Neighbours without a surface or without a real sample (non-finite input) are skipped.
      if (!centre && (!svgfValid(packedQ) || imageLoad(historyLength, q).x <= 0.0)) continue;
      SvgfSurface sq = svgfUnpack(packedQ);
      float wz = svgfDepthTerm(sp, sq.z, pc.phiDepth, length(vec2(x, y)));
      float wn = svgfNormalWeight(sp.n, sq.n, pc.phiNormal);
      vec4 m = imageLoad(moments, q);
      float lqd = luminance(imageLoad(diffuseIn, q).rgb);
      float lqs = luminance(imageLoad(specularIn, q).rgb);
      float w1 = centre ? 1.0 : wn * exp(-wz - abs(ld - lqd) / phiL);
      float w2 = centre ? 1.0 : wn * exp(-wz - abs(ls - lqs) / phiL);
      md += w1 * m.xy;
      wd += w1;
      ms += w2 * m.zw;
      ws += w2;
    }
  }
  md /= wd;
  ms /= ws;
  d.a = max(md.y - md.x * md.x, 0.0);
  s.a = max(ms.y - ms.x * ms.x, 0.0);
  store(p, d, s);
}
