// Next-event estimation over every light the scene has: emissive triangles (picked by power),
// punctual lights, the sun disc and the environment map (picked by luminance x solid angle).
// One light category is chosen uniformly among those present. lightPdf() gives the density a
// direction found by BSDF sampling would have had, for MIS.
#ifndef GUIDEGRAPH_SCENE_LIGHTS_GLSL
#define GUIDEGRAPH_SCENE_LIGHTS_GLSL

#include "common/light_sampling.glsl"
#include "common/scene.glsl"

layout(binding = 27, std430) readonly buffer EmissiveTriangles { EmissiveTriangle e[]; } emissiveTriangles;
layout(binding = 28, std430) readonly buffer EmissiveAlias { AliasEntry a[]; } emissiveAlias;
layout(binding = 29, std430) readonly buffer Lights { PunctualLight l[]; } lights;
// Per scene triangle: its index in emissiveTriangles, or ~0u; a BSDF-sampled hit on an
// emitter needs it for the light pdf.
layout(binding = 32, std430) readonly buffer EmissiveIndex { uint i[]; } emissiveIndex;
#ifdef HAS_ENV_MAP
layout(binding = 30, std430) readonly buffer EnvironmentAlias { AliasEntry a[]; } environmentAlias;
layout(binding = 31) uniform sampler2D environmentMap;
#endif

uint lightCategoryCount() {
  uint n = 0u;
#ifdef HAS_EMISSIVE_TRIANGLES
  n += sceneInfo.counts.y > 0u ? 1u : 0u;
#endif
#ifdef HAS_ANALYTIC_LIGHTS
  n += sceneInfo.counts.z > 0u ? 1u : 0u;
#endif
#ifdef HAS_SUN
  n += 1u;
#endif
#ifdef HAS_ENV_MAP
  n += 1u;
#endif
  return n;
}

// The environment is rotated about +Y by environmentParams.y.
vec3 environmentToMap(vec3 dir) {
  float a = sceneInfo.environmentParams.y, c = cos(a), s = sin(a);
  return vec3(c * dir.x + s * dir.z, dir.y, -s * dir.x + c * dir.z);
}
vec3 mapToEnvironment(vec3 dir) {
  float a = sceneInfo.environmentParams.y, c = cos(a), s = sin(a);
  return vec3(c * dir.x - s * dir.z, dir.y, s * dir.x + c * dir.z);
}

// Radiance arriving along a ray that leaves the scene: the environment plus the sun disc.
vec3 escapedRadiance(vec3 dir) {
  vec3 l = vec3(0.0);
#ifdef HAS_ENV_MAP
  // Nearest texel: the radiance is then piecewise constant like the sampling pdf, so light
  // sampling weights stay bounded (bilinear filtering puts a bright texel's light into its
  // dim, rarely sampled neighbours: fireflies).
  uvec2 size = uvec2(sceneInfo.environmentParams.zw);
  uint texel = equirectTexelIndex(equirectUv(environmentToMap(dir)), size);
  l += texelFetch(environmentMap, ivec2(texel % size.x, texel / size.x), 0).rgb * sceneInfo.environmentParams.x;
#endif
#ifdef HAS_SUN
  if (dot(dir, sceneInfo.sunDirection.xyz) >= sceneInfo.sunDirection.w) l += sceneInfo.sunRadiance.rgb;
#endif
  return l;
}

float environmentPdf(vec3 dir) {
#ifdef HAS_ENV_MAP
  vec3 d = environmentToMap(dir);
  uvec2 size = uvec2(sceneInfo.environmentParams.zw);
  uint texel = equirectTexelIndex(equirectUv(d), size);
  return equirectPdf(environmentAlias.a[texel].pdf, size, d);
#else
  return 0.0;
#endif
}

float sunPdf(vec3 dir) {
#ifdef HAS_SUN
  return dot(dir, sceneInfo.sunDirection.xyz) >= sceneInfo.sunDirection.w ? 1.0 / sceneInfo.sunRadiance.w : 0.0;
#else
  return 0.0;
#endif
}

// Solid-angle density with which sampleLight picks direction `dir` towards the escaped sky
// (environment + sun), including the category choice.
float escapedLightPdf(vec3 dir) {
  uint n = lightCategoryCount();
  return n == 0u ? 0.0 : (environmentPdf(dir) + sunPdf(dir)) / float(n);
}

// Solid-angle density with which sampleLight picks the point of scene triangle `triangle`
// at distance² dist2 whose normal makes cosine cosLight with the ray.
float emissiveLightPdf(uint triangle, float dist2, float cosLight) {
  uint n = lightCategoryCount();
  uint index = emissiveIndex.i[triangle];
  if (n == 0u || index == 0xffffffffu) return 0.0;
  EmissiveTriangle e = emissiveTriangles.e[index];
  return areaToSolidAnglePdf(emissiveAlias.a[index].pdf / e.area, dist2, cosLight) / float(n);
}

struct LightSample {
  vec3 direction;
  float distance;  // to the light point; kInfinity for the sky
  vec3 radiance;   // arriving at the shading point, unoccluded
  float pdf;       // solid angle, category choice included; 0 for a failed sample
  bool delta;      // punctual lights: no MIS
};

// u: x picks the category (its remainder picks the alias bucket), y flips the alias coin,
// zw place the point on the light.
LightSample sampleLight(vec3 position, vec4 u) {
  LightSample ls;
  ls.direction = vec3(0.0, 0.0, 1.0);
  ls.distance = 0.0;
  ls.radiance = vec3(0.0);
  ls.pdf = 0.0;
  ls.delta = false;
  uint n = lightCategoryCount();
  if (n == 0u) return ls;
  uint pick = min(uint(u.x * float(n)), n - 1u);
  u.x = u.x * float(n) - float(pick);  // reuse the remainder
  float categoryPdf = 1.0 / float(n);
  uint category = 0u;
#ifdef HAS_EMISSIVE_TRIANGLES
  if (sceneInfo.counts.y > 0u) {
    if (pick == category) {
      uint index;
      ALIAS_SAMPLE(emissiveAlias.a, sceneInfo.counts.y, u.xy, index);
      EmissiveTriangle e = emissiveTriangles.e[index];
      vec2 b = sampleUniformTriangle(u.zw);
      vec3 p0 = triangleVertex(e.triangle, 0u), p1 = triangleVertex(e.triangle, 1u), p2 = triangleVertex(e.triangle, 2u);
      vec3 p = p0 * (1.0 - b.x - b.y) + p1 * b.x + p2 * b.y;
      vec3 nLight = normalize(cross(p1 - p0, p2 - p0));
      vec3 toLight = p - position;
      float dist2 = dot(toLight, toLight);
      if (dist2 <= 0.0) return ls;
      ls.distance = sqrt(dist2);
      ls.direction = toLight / ls.distance;
      float cosLight = dot(nLight, -ls.direction);
      Material m = materials.m[sceneTriangle(e.triangle).w];
      bool seesFront = cosLight > 0.0;
      if (!seesFront && (m.flags.x & 1u) == 0u) return ls;  // the dark back of a one-sided emitter
      vec3 emission = m.emission.rgb;
#ifdef HAS_TEXTURES
      if (m.textures.w >= 0) {
        vec3 t = sampleAtlas(m.textures.w, textureUv(m, kEmissiveSlot, triangleUv(e.triangle, b))).rgb;
        emission *= m.flags.z != 0u ? srgbToLinear(t) : t;
      }
#endif
      ls.radiance = emission;
      ls.pdf = areaToSolidAnglePdf(emissiveAlias.a[index].pdf / e.area, dist2, cosLight) * categoryPdf;
      return ls;
    }
    category++;
  }
#endif
#ifdef HAS_ANALYTIC_LIGHTS
  if (sceneInfo.counts.z > 0u) {
    if (pick == category) {
      uint count = sceneInfo.counts.z;
      uint index = min(uint(u.x * float(count)), count - 1u);
      PunctualLight l = lights.l[index];
      ls.delta = true;
      ls.pdf = categoryPdf / float(count);
      if (l.positionType.w == 2.0) {
        ls.direction = -l.directionRange.xyz;
        ls.distance = kInfinity;
        ls.radiance = l.intensity.rgb;  // lux: irradiance on a surface facing the light
        return ls;
      }
      vec3 toLight = l.positionType.xyz - position;
      float dist2 = max(dot(toLight, toLight), 1e-8);
      ls.distance = sqrt(dist2);
      ls.direction = toLight / ls.distance;
      float attenuation = 1.0 / dist2;
      float range = l.directionRange.w;
      if (range > 0.0) attenuation *= sqr(clamp(1.0 - sqr(sqr(ls.distance / range)), 0.0, 1.0));
      if (l.positionType.w == 1.0) {
        float cd = dot(l.directionRange.xyz, -ls.direction);
        float scale = 1.0 / max(l.cone.y - l.cone.x, 1e-4);
        attenuation *= sqr(clamp((cd - l.cone.x) * scale, 0.0, 1.0));
      }
      ls.radiance = l.intensity.rgb * attenuation;
      return ls;
    }
    category++;
  }
#endif
#ifdef HAS_SUN
  if (pick == category) {
    // Uniform in the cone of the disc.
    float cosMax = sceneInfo.sunDirection.w;
    float cosTheta = mix(1.0, cosMax, u.z);
    float sinTheta = safeSqrt(1.0 - cosTheta * cosTheta);
    float phi = TWO_PI * u.w;
    vec3 t, bt;
    orthonormalBasis(sceneInfo.sunDirection.xyz, t, bt);
    ls.direction = normalize(toWorld(vec3(sinTheta * cos(phi), sinTheta * sin(phi), cosTheta), t, bt, sceneInfo.sunDirection.xyz));
    ls.distance = kInfinity;
    ls.radiance = escapedRadiance(ls.direction);
    ls.pdf = escapedLightPdf(ls.direction);
    return ls;
  }
  category++;
#endif
#ifdef HAS_ENV_MAP
  if (pick == category) {
    uvec2 size = uvec2(sceneInfo.environmentParams.zw);
    uint texel;
    ALIAS_SAMPLE(environmentAlias.a, size.x * size.y, u.xy, texel);
    vec2 uv = equirectTexelUv(texel, size, u.zw);
    ls.direction = mapToEnvironment(equirectDirection(uv));
    ls.distance = kInfinity;
    ls.radiance = escapedRadiance(ls.direction);
    ls.pdf = escapedLightPdf(ls.direction);
    return ls;
  }
#endif
  return ls;
}

#endif
