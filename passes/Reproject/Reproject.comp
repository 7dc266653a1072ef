#version 460
// Carries the guiding state Γ from the previous frame's pixels to this frame's: the previous
// pixel through the motion vector, validated by plane distance and normal, fetched as whole
// texels (blending two lobes' moments would make a lobe neither had), then moved from the old
// hemisphere frame into the new one. Rejected or new pixels start a new history.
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

bool acceptable(ivec2 texel, ivec2 size, vec3 position, vec3 normal, float materialId,
                float viewDistance, out vec3 previousNormal) {
  previousNormal = normal;
  if (any(lessThan(texel, ivec2(0))) || any(greaterThanEqual(texel, size))) return false;
  vec4 previous = imageLoad(prevPosW, texel);
  if (previous.w == 0.0) return false;
  float planeDistance = abs(dot(previous.xyz - position, normal));
  if (!(planeDistance <= pc.depthThreshold * viewDistance)) return false;
  vec4 previousNormalId = imageLoad(prevNormW, texel);
  previousNormal = normalize(previousNormalId.xyz);
  // A hard geometric cut: another material is another surface, however close and parallel.
  if (pc.materialCut != 0u && previousNormalId.w != 0.0 && materialId != 0.0 &&
      previousNormalId.w != materialId) {
    return false;
  }
  return dot(previousNormal, normal) >= pc.normalThreshold;
}

// The previous position of this pixel's centre in texel units (texel centres at .5); false
// when the motion vector does not give a finite one.
bool previousTexelPosition(ivec2 pixel, ivec2 size, out vec2 texelPosition) {
  vec2 previous = (vec2(pixel) + 0.5) / vec2(size) + imageLoad(mvec, pixel).xy;
  texelPosition = previous * vec2(size) - 0.5;
  return isFiniteFloat(texelPosition.x) && isFiniteFloat(texelPosition.y);
}

// The four texels around texelPosition, nearest first, the two edge neighbours ordered by
// which axis is closer to its far texel.
void texelsNearestFirst(vec2 texelPosition, out ivec2 texels[4]) {
  ivec2 base = ivec2(floor(texelPosition));
  vec2 f = texelPosition - vec2(base);
  ivec2 nearest = ivec2(round(f));
  ivec2 candidates[4] = ivec2[4](nearest, ivec2(1 - nearest.x, nearest.y),
                                 ivec2(nearest.x, 1 - nearest.y), ivec2(1) - nearest);
  if (abs(f.y - 0.5) < abs(f.x - 0.5)) {
    ivec2 t = candidates[1];
    candidates[1] = candidates[2];
    candidates[2] = t;
  }
  for (int i = 0; i < 4; ++i) texels[i] = base + candidates[i];
}

// The texel's lobes move whole and in order (never blended with another texel's set), from
// the old hemisphere frame into the new. A lobe whose mean falls below the new hemisphere
// restarts wide at the centre with the smallest weight; false when every lobe does (the
// history restarts) or when the old state is not finite.
bool moveLobes(ivec2 texel, vec3 oldNormal, vec3 normal, out GuidingState lobes[GUIDING_LOBES]) {
  for (int j = 0; j < GUIDING_LOBES; ++j) {
    lobes[j] = GuidingState(imageLoad(prevMoments, GUIDING_TEXEL(texel, j)),
                            imageLoad(prevState, GUIDING_TEXEL(texel, j)));
    if (!guidingStateFinite(lobes[j])) return false;
  }
  // Identical normals give identical frames: skip the round trip and its rounding.
  bool sameFrame = pc.transformStatistics == 0u || oldNormal == normal;
  mat3 fromFrame = hemisphereFrame(oldNormal), toFrame = hemisphereFrame(normal);
  uint keptLobes = 0u;
  for (int j = 0; j < GUIDING_LOBES; ++j) {
    if (sameFrame || guidingChangeFrame(lobes[j], fromFrame, toFrame)) {
      ++keptLobes;
    } else {
      vec4 extra = lobes[j].extra;
      lobes[j] = guidingInitialState();
      lobes[j].extra = vec4(lobes[j].extra.x, GUIDING_MIN_WEIGHT / float(GUIDING_LOBES), extra.zw);
    }
  }
  return keptLobes > 0u;
}

void main() {
  ivec2 pixel = ivec2(gl_GlobalInvocationID.xy);
  ivec2 size = ivec2(frameData.frameInfo.xy);
  if (any(greaterThanEqual(pixel, size))) return;
  GuidingState lobes[GUIDING_LOBES];
  for (int j = 0; j < GUIDING_LOBES; ++j) lobes[j] = guidingInitialState();
  vec4 position = imageLoad(posW, pixel);
  if (pc.historyValid == 0u || position.w == 0.0) {
    store(pixel, lobes);
    return;
  }
  vec4 normalId = imageLoad(normW, pixel);
  vec3 normal = normalize(normalId.xyz);
  float viewDistance = max(distance(position.xyz, frameData.cameraPosition.xyz), 1e-6);
  // On a glossy surface the target Li fr cos follows the view: a lobe learned for another
  // view direction points at the old reflection, and with pi near its maximum the BRDF's own
  // peak would be left to the small BRDF share (fireflies). Such history starts again.
  if (imageLoad(specRough, pixel).y < pc.glossyRoughness) {
    vec3 view = normalize(frameData.cameraPosition.xyz - position.xyz);
    vec3 previousView = normalize(frameData.previousCameraPosition.xyz - position.xyz);
    if (!(dot(view, previousView) >= pc.viewThreshold)) {
      store(pixel, lobes);
      return;
    }
  }
  vec2 texelPosition;
  if (!previousTexelPosition(pixel, size, texelPosition)) {
    store(pixel, lobes);
    return;
  }
  // The first of the four texels around it that passes the tests is taken whole.
  ivec2 texels[4];
  texelsNearestFirst(texelPosition, texels);
  for (int i = 0; i < 4; ++i) {
    vec3 oldNormal;
    if (!acceptable(texels[i], size, position.xyz, normal, normalId.w, viewDistance, oldNormal))
      continue;
    GuidingState moved[GUIDING_LOBES];
    if (moveLobes(texels[i], oldNormal, normal, moved)) lobes = moved;
    break;
  }
  store(pixel, lobes);
}
