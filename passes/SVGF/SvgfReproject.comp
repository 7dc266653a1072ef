#version 460
// SVGF stage 2: temporal accumulation. This frame's demodulated diffuse and specular
// illumination are blended with last frame's filtered colour (the feedback tap), found by the
// motion vector: the 2x2 bilinear taps whose depth and normal match, or, when none does, the
// matching taps of a 3x3 box. Luminance moments are integrated alongside (unfiltered), and
// the per-pixel history length counts the frames accumulated. Non-finite input counts as
// zero and restarts the history. HAS_POSW: the current point's depth in the previous camera
// comes from its world position, so the depth test holds under camera motion.
#include "SVGF/svgf_common.glsl"
#ifdef HAS_POSW
#include "common/frame.glsl"
#endif

layout(local_size_x = 8, local_size_y = 8) in;
layout(binding = 0, rgba32f) uniform readonly image2D diffuseIllumination;
layout(binding = 1, rgba32f) uniform readonly image2D specularIllumination;
layout(binding = 2, rg32f) uniform readonly image2D mvec;
layout(binding = 3, rgba32f) uniform readonly image2D surfaceCur;
layout(binding = 4, rgba32f) uniform readonly image2D surfacePrev;
layout(binding = 5, rgba32f) uniform readonly image2D historyDiffuse;
layout(binding = 6, rgba32f) uniform readonly image2D historySpecular;
layout(binding = 7, rgba32f) uniform readonly image2D momentsPrev;
layout(binding = 8, r32f) uniform readonly image2D lengthPrev;
layout(binding = 9, rgba32f) uniform writeonly image2D diffuseOut;
layout(binding = 10, rgba32f) uniform writeonly image2D specularOut;
layout(binding = 11, rgba32f) uniform writeonly image2D momentsOut;
layout(binding = 12, r32f) uniform writeonly image2D lengthOut;
#ifdef HAS_POSW
layout(binding = 13, rgba32f) uniform readonly image2D posW;
#endif

layout(push_constant) uniform Constants {
  float alphaColor;
  float alphaMoments;
  float maxHistory;
  uint historyValid;  // 0 on the first frame after compile or reset
} pc;

ivec2 size;
SvgfSurface cur;
float zExpected;  // this pixel's depth as the previous camera saw it

// Whether last frame's pixel q saw the same surface as this pixel.
bool consistent(ivec2 q) {
  if (any(lessThan(q, ivec2(0))) || any(greaterThanEqual(q, size))) return false;
  vec4 prev = imageLoad(surfacePrev, q);
  if (!svgfValid(prev)) return false;
  // The taps are up to a pixel from the reprojected point: allow a few pixels' depth change.
  float tolerance = 4.0 * max(cur.dz, prev.y) + 2e-3 * zExpected;
  if (abs(prev.x - zExpected) > tolerance) return false;
  return dot(svgfDecodeNormal(prev.zw), cur.n) >= 0.9;
}

struct History {
  vec3 diffuse, specular;
  vec4 moments;
  float frames;
};

bool tap(ivec2 q, float w, inout History h, inout float wsum) {
  vec3 d = imageLoad(historyDiffuse, q).rgb;
  vec3 s = imageLoad(historySpecular, q).rgb;
  vec4 m = imageLoad(momentsPrev, q);
  float l = imageLoad(lengthPrev, q).x;
  if (!isFiniteVec(d) || !isFiniteVec(s) || !svgfFinite4(m) || !isFiniteFloat(l)) return false;
  h.diffuse += w * d;
  h.specular += w * s;
  h.moments += w * m;
  h.frames += w * l;
  wsum += w;
  return true;
}

void main() {
  ivec2 p = ivec2(gl_GlobalInvocationID.xy);
  size = imageSize(diffuseOut);
  if (any(greaterThanEqual(p, size))) return;
  vec3 d = imageLoad(diffuseIllumination, p).rgb;
  vec3 s = imageLoad(specularIllumination, p).rgb;
  bool finiteInput = isFiniteVec(d) && isFiniteVec(s);
  if (!finiteInput) {
    d = vec3(0.0);
    s = vec3(0.0);
  }
  float ld = luminance(d), ls = luminance(s);
  vec4 moments = vec4(ld, ld * ld, ls, ls * ls);

  vec4 packedCur = imageLoad(surfaceCur, p);
  if (!svgfValid(packedCur)) {
    // No surface (sky): nothing to accumulate or filter; passed through as it is.
    imageStore(diffuseOut, p, vec4(d, 0.0));
    imageStore(specularOut, p, vec4(s, 0.0));
    imageStore(momentsOut, p, moments);
    imageStore(lengthOut, p, vec4(0.0));
    return;
  }
  cur = svgfUnpack(packedCur);
  zExpected = cur.z;
#ifdef HAS_POSW
  vec4 world = imageLoad(posW, p);
  if (world.w != 0.0 && isFiniteVec(world.xyz)) {
    float w = (frameData.previousViewProjection * vec4(world.xyz, 1.0)).w;
    if (isFiniteFloat(w) && w > 0.0) zExpected = w;
  }
#endif

  History h = History(vec3(0.0), vec3(0.0), vec4(0.0), 0.0);
  float wsum = 0.0;
  vec2 motion = imageLoad(mvec, p).xy;
  if (pc.historyValid != 0u && finiteInput && isFiniteFloat(motion.x) &&
      isFiniteFloat(motion.y)) {
    // Pixel centres are at integer + 0.5, so this is last frame's position in texel units
    // relative to texel centres.
    vec2 prevPos = vec2(p) + motion * vec2(size);
    ivec2 base = ivec2(floor(prevPos));
    vec2 f = prevPos - vec2(base);
    for (int i = 0; i < 4; ++i) {
      ivec2 o = ivec2(i & 1, i >> 1);
      float w = (o.x == 1 ? f.x : 1.0 - f.x) * (o.y == 1 ? f.y : 1.0 - f.y);
      if (w <= 0.0 || !consistent(base + o)) continue;
      tap(base + o, w, h, wsum);
    }
    if (wsum < 1e-3) {
      // The bilinear footprint failed (an edge or a thin feature): any matching texel of the
      // 3x3 box around the reprojected point, weighted equally.
      h = History(vec3(0.0), vec3(0.0), vec4(0.0), 0.0);
      wsum = 0.0;
      ivec2 centre = ivec2(floor(prevPos + 0.5));
      for (int y = -1; y <= 1; ++y) {
        for (int x = -1; x <= 1; ++x) {
          ivec2 q = centre + ivec2(x, y);
          if (consistent(q)) tap(q, 1.0, h, wsum);
        }
      }
    }
  }

  bool found = wsum >= 1e-3;
  float historyLength = 0.0;  // a restarted history after non-finite input
  vec3 diffuse = d, specular = s;
  if (found) {
    h.diffuse /= wsum;
    h.specular /= wsum;
    h.moments /= wsum;
    h.frames /= wsum;
    historyLength = min(floor(h.frames + 0.5) + 1.0, pc.maxHistory);
    // A running mean for the first frames, then the exponential moving average.
    float ac = max(pc.alphaColor, 1.0 / historyLength);
    float am = max(pc.alphaMoments, 1.0 / historyLength);
    diffuse = mix(h.diffuse, d, ac);
    specular = mix(h.specular, s, ac);
    moments = mix(h.moments, moments, am);
  } else if (finiteInput) {
    historyLength = 1.0;
  }
  float varianceD = max(moments.y - moments.x * moments.x, 0.0);
  float varianceS = max(moments.w - moments.z * moments.z, 0.0);
  imageStore(diffuseOut, p, vec4(diffuse, varianceD));
  imageStore(specularOut, p, vec4(specular, varianceS));
  imageStore(momentsOut, p, moments);
  imageStore(lengthOut, p, vec4(historyLength));
}
