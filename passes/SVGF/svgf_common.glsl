// Shared by the SVGF stages: the packed surface (linear depth, its screen-space derivative and
// an octahedral normal in one rgba32f texel) and the edge-stopping weights of the paper.
#ifndef SVGF_COMMON_GLSL
#define SVGF_COMMON_GLSL

#include "common/color.glsl"
#include "common/math.glsl"

// Octahedral normal encoding (two floats in [-1, 1]).
vec2 svgfSignNotZero(vec2 v) { return vec2(v.x >= 0.0 ? 1.0 : -1.0, v.y >= 0.0 ? 1.0 : -1.0); }

vec2 svgfEncodeNormal(vec3 n) {
  n /= abs(n.x) + abs(n.y) + abs(n.z);
  return n.z >= 0.0 ? n.xy : (1.0 - abs(n.yx)) * svgfSignNotZero(n.xy);
}

vec3 svgfDecodeNormal(vec2 e) {
  vec3 n = vec3(e, 1.0 - abs(e.x) - abs(e.y));
  if (n.z < 0.0) n.xy = (1.0 - abs(n.yx)) * svgfSignNotZero(n.xy);
  return normalize(n);
}

// A packed texel: x linear depth (0: no surface), y |dz/dx| + |dz/dy|, zw the normal.
struct SvgfSurface {
  float z;
  float dz;
  vec3 n;
};

bool svgfValid(vec4 packed) { return packed.x > 0.0; }

SvgfSurface svgfUnpack(vec4 packed) {
  SvgfSurface s;
  s.z = packed.x;
  s.dz = packed.y;
  s.n = svgfValid(packed) ? svgfDecodeNormal(packed.zw) : vec3(0.0);
  return s;
}

// exp(-w) of the depth test, w = |z(p) - z(q)| / (phiDepth |grad z| |p - q| + eps).
float svgfDepthTerm(SvgfSurface p, float zq, float phiDepth, float distance) {
  return abs(p.z - zq) / (phiDepth * max(p.dz, 1e-8) * distance + 1e-8);
}

float svgfNormalWeight(vec3 np, vec3 nq, float phiNormal) {
  float c = max(dot(np, nq), 0.0);
  return phiNormal > 0.0 ? pow(c, phiNormal) : 1.0;
}

bool svgfFinite4(vec4 v) { return isFiniteVec(v.xyz) && isFiniteFloat(v.w); }

#endif
