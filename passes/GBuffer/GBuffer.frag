#version 460
#include "common/frame.glsl"
#include "common/scene.glsl"

layout(push_constant) uniform Constants { vec2 jitter; } pc;

layout(location = 0) in vec3 inPosition;
layout(location = 1) in vec3 inNormal;
layout(location = 2) in vec2 inUv;
layout(location = 3) in vec4 inTangent;
layout(location = 4) in vec4 inClip;
layout(location = 5) in vec4 inPreviousClip;
layout(location = 6) flat in uint inTriangle;

layout(location = 0) out vec4 posW;
layout(location = 1) out vec4 normW;
layout(location = 2) out vec4 faceNormalW;
layout(location = 3) out vec4 baseColor;
layout(location = 4) out vec4 specRough;
layout(location = 5) out vec4 emissive;
layout(location = 6) out vec2 mvec;
layout(location = 7) out vec2 linearZ;

// NDC (+Y up, as the flipped viewport maps it) to UV with row 0 at the top.
vec2 ndcToUv(vec2 ndc) { return vec2(0.5 + 0.5 * ndc.x, 0.5 - 0.5 * ndc.y); }

void main() {
  uint triangle = inTriangle;
#ifdef HAS_ALPHA_MASK
  Material m = materials.m[sceneTriangle(triangle).w];
  if ((m.flags.x & 2u) != 0u) {
    float alpha = m.baseColor.a * (m.textures.x >= 0 ? sampleAtlas(m.textures.x, textureUv(m, kBaseColorSlot, inUv)).a : 1.0);
    if (alpha < m.emission.a) discard;
  }
#endif
  vec3 view = normalize(inPosition - frameData.cameraPosition.xyz);
  Surface s = surfaceFromAttributes(triangle, inPosition, inNormal, inUv, inTangent, view);
  posW = vec4(s.position, 1.0);
  // w: the material's index + 1 (0: unknown), Reproject's hard geometric cut.
  normW = vec4(s.shadingNormal, float(sceneTriangle(triangle).w) + 1.0);
  faceNormalW = vec4(s.geometricNormal, 0.0);
  baseColor = vec4(s.baseColor, s.metallic);
  // z, w: glass (KHR_materials_transmission) and the relative index the camera ray meets.
  specRough = vec4(s.specular, s.roughness, s.transmission, s.eta);
  emissive = vec4(emittedRadiance(s), 1.0);
  mvec = ndcToUv(inPreviousClip.xy / inPreviousClip.w) - ndcToUv(inClip.xy / inClip.w);
  float depth = dot(inPosition - frameData.cameraPosition.xyz, frameData.cameraForward.xyz);
  linearZ = vec2(depth, fwidth(depth));
}
