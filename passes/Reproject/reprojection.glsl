// Carrying Γ from the previous frame's pixels to this frame's, for Reproject.comp and for
// MixtureUpdate.comp (which trains in the same dispatch): the previous pixel through the
// motion vector, validated by plane distance and normal, fetched as whole texels (blending two
// lobes' moments would make a lobe neither had), then moved from the old hemisphere frame
// into the new. Rejected or new pixels start a new history.
//
// The including shader declares the images mvec, specRough, prevPosW, prevNormW, prevMoments
// and prevState, and push constants named as Reproject's parameters (reproject_params.h)
// plus historyValid.
#ifndef GUIDEGRAPH_REPROJECTION_GLSL
#define GUIDEGRAPH_REPROJECTION_GLSL

#include "common/frame.glsl"
#include "common/guiding.glsl"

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

// This pixel's lobes carried from last frame: the initial state where there is no history or
// it is rejected. `windowTexel` is last frame's texel the lobes came from, or where none was
// accepted the one nearest the motion vector's position; (-1, -1) without history or when
// that lies off the image (where the previous frame's VPLs of this surface are).
void reprojectLobes(ivec2 pixel, ivec2 size, vec4 position, out GuidingState lobes[GUIDING_LOBES],
                    out ivec2 windowTexel) {
  for (int j = 0; j < GUIDING_LOBES; ++j) lobes[j] = guidingInitialState();
  windowTexel = ivec2(-1);
  if (pc.historyValid == 0u || position.w == 0.0) return;
  vec2 texelPosition;
  if (!previousTexelPosition(pixel, size, texelPosition)) return;
  ivec2 texels[4];
  texelsNearestFirst(texelPosition, texels);
  if (all(greaterThanEqual(texels[0], ivec2(0))) && all(lessThan(texels[0], size)))
    windowTexel = texels[0];
  vec4 normalId = imageLoad(normW, pixel);
  vec3 normal = normalize(normalId.xyz);
  float viewDistance = max(distance(position.xyz, frameData.cameraPosition.xyz), 1e-6);
  // On a glossy surface the target Li fr cos follows the view: a lobe learned for another
  // view direction points at the old reflection, and with pi near its maximum the BRDF's own
  // peak would be left to the small BRDF share (fireflies). Such history starts again.
  if (imageLoad(specRough, pixel).y < pc.glossyRoughness) {
    vec3 view = normalize(frameData.cameraPosition.xyz - position.xyz);
    vec3 previousView = normalize(frameData.previousCameraPosition.xyz - position.xyz);
    if (!(dot(view, previousView) >= pc.viewThreshold)) return;
  }
  // The first of the four texels around it that passes the tests is taken whole.
  for (int i = 0; i < 4; ++i) {
    vec3 oldNormal;
    if (!acceptable(texels[i], size, position.xyz, normal, normalId.w, viewDistance, oldNormal))
      continue;
    windowTexel = texels[i];
    GuidingState moved[GUIDING_LOBES];
    if (moveLobes(texels[i], oldNormal, normal, moved)) lobes = moved;
    break;
  }
}

#endif  // GUIDEGRAPH_REPROJECTION_GLSL
