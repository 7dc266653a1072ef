#version 460
// SVGF stage 4, run `iterations` times: one level of the edge-avoiding a-trous wavelet
// transform. A 5x5 B-spline kernel with taps 2^i pixels apart, each tap weighted by depth
// (gradient-scaled), normal (power phiNormal) and luminance, the latter relative to the
// standard deviation of the 3x3-Gaussian-prefiltered variance. Diffuse and specular share the
// depth and normal weights and have their own luminance weights. The variance is filtered
// along with squared weights. FEEDBACK: also writes the colour history (the feedback tap).
#include "SVGF/svgf_common.glsl"

layout(local_size_x = 8, local_size_y = 8) in;
layout(binding = 0, rgba32f) uniform readonly image2D diffuseIn;
layout(binding = 1, rgba32f) uniform readonly image2D specularIn;
layout(binding = 2, rgba32f) uniform readonly image2D surface;
layout(binding = 3, rgba32f) uniform writeonly image2D diffuseOut;
layout(binding = 4, rgba32f) uniform writeonly image2D specularOut;
#ifdef FEEDBACK
layout(binding = 5, rgba32f) uniform writeonly image2D historyDiffuse;
layout(binding = 6, rgba32f) uniform writeonly image2D historySpecular;
#endif

layout(push_constant) uniform Constants {
  float phiColor;
  float phiNormal;
  float phiDepth;
  int stepSize;  // 2^iteration
} pc;

void store(ivec2 p, vec4 d, vec4 s) {
  imageStore(diffuseOut, p, d);
  imageStore(specularOut, p, s);
#ifdef FEEDBACK
  imageStore(historyDiffuse, p, d);
  imageStore(historySpecular, p, s);
#endif
}

const float kSpline[3] = float[3](3.0 / 8.0, 1.0 / 4.0, 1.0 / 16.0);
const float kGauss[2] = float[2](1.0 / 2.0, 1.0 / 4.0);

void main() {
  ivec2 p = ivec2(gl_GlobalInvocationID.xy);
  ivec2 size = imageSize(diffuseOut);
  if (any(greaterThanEqual(p, size))) return;
  vec4 d = imageLoad(diffuseIn, p);
  vec4 s = imageLoad(specularIn, p);
  vec4 packedP = imageLoad(surface, p);
  if (!svgfValid(packedP)) {
    store(p, d, s);
    return;
  }
  SvgfSurface sp = svgfUnpack(packedP);

  // 3x3 Gaussian of the variance over the surface pixels around p (step 1).
  vec2 gv = vec2(0.0);
  float gw = 0.0;
  for (int y = -1; y <= 1; ++y) {
    for (int x = -1; x <= 1; ++x) {
      ivec2 q = p + ivec2(x, y);
      if (any(lessThan(q, ivec2(0))) || any(greaterThanEqual(q, size))) continue;
      if (!svgfValid(imageLoad(surface, q))) continue;
      float k = kGauss[abs(x)] * kGauss[abs(y)];
      gv += k * vec2(imageLoad(diffuseIn, q).a, imageLoad(specularIn, q).a);
      gw += k;
    }
  }
  gv /= gw;
  vec2 phiL = max(pc.phiColor * sqrt(max(gv, vec2(0.0)) + 1e-10), vec2(1e-10));

  float ld = luminance(d.rgb), ls = luminance(s.rgb);
  float centreWeight = kSpline[0] * kSpline[0];
  vec3 sumD = centreWeight * d.rgb, sumS = centreWeight * s.rgb;
  float varD = centreWeight * centreWeight * d.a, varS = centreWeight * centreWeight * s.a;
  float wD = centreWeight, wS = centreWeight;
  for (int y = -2; y <= 2; ++y) {
    for (int x = -2; x <= 2; ++x) {
      if (x == 0 && y == 0) continue;
      ivec2 q = p + ivec2(x, y) * pc.stepSize;
      if (any(lessThan(q, ivec2(0))) || any(greaterThanEqual(q, size))) continue;
      vec4 packedQ = imageLoad(surface, q);
      if (!svgfValid(packedQ)) continue;
      SvgfSurface sq = svgfUnpack(packedQ);
      float h = kSpline[abs(x)] * kSpline[abs(y)];
      float wz = svgfDepthTerm(sp, sq.z, pc.phiDepth, float(pc.stepSize) * length(vec2(x, y)));
      float wn = h * svgfNormalWeight(sp.n, sq.n, pc.phiNormal);
      vec4 qd = imageLoad(diffuseIn, q);
      vec4 qs = imageLoad(specularIn, q);
      float w1 = wn * exp(-wz - abs(ld - luminance(qd.rgb)) / phiL.x);
      float w2 = wn * exp(-wz - abs(ls - luminance(qs.rgb)) / phiL.y);
      sumD += w1 * qd.rgb;
      varD += w1 * w1 * qd.a;
      wD += w1;
      sumS += w2 * qs.rgb;
      varS += w2 * w2 * qs.a;
      wS += w2;
    }
  }
  store(p, vec4(sumD / wD, varD / (wD * wD)), vec4(sumS / wS, varS / (wS * wS)));
}
