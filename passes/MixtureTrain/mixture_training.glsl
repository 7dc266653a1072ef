// One online-EM step of a pixel's lobes on the VPLs of its window (the paper's training), for
// MixtureTrain.comp (this frame's VPLs, after the trace) and MixtureUpdate.comp (last frame's,
// before it, fused with the reprojection). Each pixel trains on the VPL at the window's centre
// and N - 1 others of its 5x5 window, N = (1 - min(k / kMax, 1)) * 15 + 5, or (window 7 or 9,
// beyond the paper) on up to 25 of its wider window's VPLs that carry light. A VPL traced
// from another point x' is re-targeted: the direction from this pixel's x to its hit y,
// weighted by this pixel's target luminance(Li fr cos) over the density with which that
// direction was generated, converted to solid angle at x. Only BRDF-sampled VPLs train
// (unless allSamples). Every neighbour trains, whatever surface it shows: keeping only those
// on x's surface (bench-ceiling's pooling rule) measured worse, fewer samples costing more
// than mismatched ones (docs/guiding.md).
//
// The including shader declares the images normW, baseColor, specRough, MIXTURE_VPLS (the
// VPL buffer that trains), MIXTURE_VPL_SOURCES (the image of the positions its VPLs were traced
// from) and the push constants named as MixtureTrain's parameters (mixture_train_params.h).
#ifndef GUIDEGRAPH_MIXTURE_TRAINING_GLSL
#define GUIDEGRAPH_MIXTURE_TRAINING_GLSL

#include "common/brdf.glsl"
#include "common/color.glsl"
#include "common/frame.glsl"
#include "common/guiding.glsl"
#include "common/random.glsl"
#include "common/vpl.glsl"

#define TILE 8
#ifndef MIXTURE_WINDOW_RADIUS  // MixtureTrain.window: 5x5 (the paper's), 7x7 or 9x9
#define MIXTURE_WINDOW_RADIUS 2
#endif
#define APRON MIXTURE_WINDOW_RADIUS
#define WINDOW (2 * APRON + 1)
#define NEIGHBOURS (WINDOW * WINDOW - 1)
#define SPAN (TILE + 2 * APRON)

// The window's VPLs are read either from shared memory, preloaded once per workgroup (the
// paper's; MIXTURE_PRELOAD, what GPUs want), or straight from the VPL buffer and the positions (what
// CPU devices want: lavapipe runs a workgroup's barrier as coroutine switches, and its
// "shared" memory is the same cache as the buffer). Both give the same samples in the same
// order, so the same result (MixtureTrain.preload).
#ifdef MIXTURE_PRELOAD
// The tile plus apron: hit, pdfs, radiance, flags and the position the VPL was generated at.
shared vec4 sharedHit[SPAN * SPAN];       // y (or direction when escaped), w: BRDF pdf
shared vec4 sharedRadiance[SPAN * SPAN];  // Li, w: flags
shared vec4 sharedNormal[SPAN * SPAN];    // normal at y, w: sampling pdf
shared vec3 sharedSource[SPAN * SPAN];    // x' of the pixel that traced it

void preload(ivec2 tileOrigin, ivec2 size) {
  for (uint i = gl_LocalInvocationIndex; i < SPAN * SPAN; i += TILE * TILE) {
    ivec2 p = tileOrigin - APRON + ivec2(i % SPAN, i / SPAN);
    if (any(lessThan(p, ivec2(0))) || any(greaterThanEqual(p, size))) {
      sharedRadiance[i] = vec4(0.0);
      continue;
    }
    Vpl record = MIXTURE_VPLS.v[uint(p.y) * uint(size.x) + uint(p.x)];
    sharedHit[i] = record.positionPdf;
    sharedRadiance[i] = record.radianceFlags;
    sharedNormal[i] = record.normalPdf;
    sharedSource[i] = imageLoad(MIXTURE_VPL_SOURCES, p).xyz;
  }
}

uint windowSlot(ivec2 centre, ivec2 offset, ivec2 size) {  // centre: this pixel
  ivec2 local = ivec2(gl_LocalInvocationID.xy) + APRON + offset;
  return uint(local.y * SPAN + local.x);
}
vec4 windowRadiance(uint slot) { return sharedRadiance[slot]; }
vec4 windowHit(uint slot) { return sharedHit[slot]; }
vec4 windowNormal(uint slot) { return sharedNormal[slot]; }
vec3 windowSource(uint slot, ivec2 size) { return sharedSource[slot]; }
#else
const uint kOutsideImage = 0xffffffffu;
uint windowSlot(ivec2 centre, ivec2 offset, ivec2 size) {
  ivec2 p = centre + offset;
  if (any(lessThan(p, ivec2(0))) || any(greaterThanEqual(p, size))) return kOutsideImage;
  return uint(p.y) * uint(size.x) + uint(p.x);
}
vec4 windowRadiance(uint slot) {
  // Flags 0: skipped.
  return slot == kOutsideImage ? vec4(0.0) : MIXTURE_VPLS.v[slot].radianceFlags;
}
vec4 windowHit(uint slot) { return MIXTURE_VPLS.v[slot].positionPdf; }
vec4 windowNormal(uint slot) { return MIXTURE_VPLS.v[slot].normalPdf; }
vec3 windowSource(uint slot, ivec2 size) {
  return imageLoad(MIXTURE_VPL_SOURCES, ivec2(slot % uint(size.x), slot / uint(size.x))).xyz;
}
#endif

// Glass is never guided (GuidedPathTrace.comp): its lobes stay at the initial state, so a
// pixel that stops seeing glass starts from scratch rather than from a meaningless fit.
bool transmitsAt(ivec2 pixel, vec4 specRoughness) {
  return specRoughness.z * (1.0 - imageLoad(baseColor, pixel).a) > 0.0;
}

// Amortised training (interval > 1): a tile's turn comes in one frame of `interval`, the
// tiles staggered so each frame trains about 1/interval of them. Out of turn a pixel passes
// its reprojected state on (but at glass, which keeps none), unless its history is still
// young (k < freshEpochs: a disocclusion, a rejected or restarted history), which trains
// every frame: the step (k + 1)^-stepExponent of a converged pixel moves its lobe little,
// while a new one learns most from its first frames. With freshEpochs 0 whole workgroups
// skip, so no SIMD lane or GPU wave idles beside one that trains. `vplFrame`: the frame
// whose VPLs train.
bool tileTrainsThisFrame(uint vplFrame) {
  if (pc.interval <= 1u) return true;
  uvec2 tile = gl_WorkGroupID.xy;
  return (tile.x + 3u * tile.y + vplFrame) % pc.interval == 0u;
}

// One training step of `lobes`, the state of the pixel at `position` (a surface, not glass)
// on the VPLs around `windowCentre`; ownVplAtX: the VPL there was traced from this x.
void trainLobes(ivec2 pixel, ivec2 windowCentre, bool ownVplAtX, uint vplFrame, ivec2 size,
                vec4 position, vec4 sr, inout GuidingState lobes[GUIDING_LOBES]) {
  vec3 x = position.xyz;
  vec3 n = normalize(imageLoad(normW, pixel).xyz);
  mat3 frame = hemisphereFrame(n);
  vec3 woLocal = transpose(frame) * normalize(frameData.cameraPosition.xyz - x);
  woLocal = normalize(vec3(woLocal.xy, max(woLocal.z, 1e-4)));
  vec4 bm = imageLoad(baseColor, pixel);
  BrdfParams m;
  m.baseColor = bm.rgb;
  m.metallic = bm.a;
  m.specular = sr.x;
  m.roughness = sr.y;

  float epochs = min(lobes[0].extra.z, pc.kMax);
  uint count = pc.fixedSamples > 0u ? pc.fixedSamples : guidingSampleCount(epochs, pc.kMax);
  count = pc.neighbours == 0u ? 1u : min(count, GUIDING_MAX_SAMPLES);
  // Own VPL first, then the others of the window in a random order (a random start and a
  // stride coprime to their number walk a permutation). A 5x5 window considers the first
  // `count` (the paper's N); a wider one considers all and keeps up to GUIDING_MAX_SAMPLES of
  // those that carry light, the batch standing for all it considered (batchSamples).
  Rng rng = rngInit(uvec2(pixel), vplFrame ^ 0x9e3779b9u, frameData.frameInfo.w);
#if NEIGHBOURS == 80
  const uint strides[8] = uint[8](1u, 3u, 7u, 9u, 11u, 13u, 17u, 19u);
#else  // 24 or 48: both 2^a 3
  const uint strides[8] = uint[8](1u, 5u, 7u, 11u, 13u, 17u, 19u, 23u);
#endif
  uint start = min(uint(rngNext(rng) * float(NEIGHBOURS)), uint(NEIGHBOURS - 1));
  uint stride = strides[min(uint(rngNext(rng) * 8.0), 7u)];
  uint required = pc.allSamples != 0u ? VPL_VALID : (VPL_VALID | VPL_BRDF_SAMPLED);
  uint considered = pc.neighbours == 0u ? 1u : (NEIGHBOURS == 24 ? count : uint(NEIGHBOURS + 1));

  vec2 squarePoints[GUIDING_MAX_SAMPLES];
  float weights[GUIDING_MAX_SAMPLES];
  float brdfPdfs[GUIDING_MAX_SAMPLES];
  float sourcePdfs[GUIDING_MAX_SAMPLES];  // < 0: not a training sample
  for (uint j = 0u; j < GUIDING_MAX_SAMPLES; ++j) {
    weights[j] = 0.0;
    squarePoints[j] = vec2(0.5);
    brdfPdfs[j] = 0.0;
    sourcePdfs[j] = -1.0;
  }
  uint batched = 0u, lit = 0u, arrived = 0u;
  for (uint j = 0u; j < considered; ++j) {
    ivec2 offset = ivec2(0);
    if (j > 0u) {
      uint k = (start + (j - 1u) * stride) % uint(NEIGHBOURS);
      k += k >= uint(NEIGHBOURS / 2) ? 1u : 0u;  // skip the centre of the window
      offset = ivec2(int(k % uint(WINDOW)) - APRON, int(k / uint(WINDOW)) - APRON);
    }
    uint slot = windowSlot(windowCentre, offset, size);
    vec4 radianceFlags = windowRadiance(slot);
    uint flags = floatBitsToUint(radianceFlags.w);
    if ((flags & required) != required) continue;
    vec4 hit = windowHit(slot);
    vec4 normalPdf = windowNormal(slot);
    float sourcePdf = pc.allSamples != 0u ? normalPdf.w : hit.w;
    vec3 direction;
    float pdf;
    if ((flags & VPL_ESCAPED) != 0u) {
      direction = hit.xyz;  // distant: the same direction from every pixel
      pdf = sourcePdf;
    } else {
      vec3 toHit = hit.xyz - x;
      float d2 = dot(toHit, toHit);
      if (!(d2 > 0.0)) continue;
      direction = toHit * inversesqrt(d2);
      // The centre's VPL may have been traced from x; any other is re-targeted from where it
      // was traced.
      pdf = j == 0u && ownVplAtX
                ? sourcePdf
                : retargetedPdf(sourcePdf, windowSource(slot, size), x, hit.xyz, normalPdf.xyz);
    }
    vec3 wiLocal = transpose(frame) * direction;
    if (!(wiLocal.z > 0.0) || !(pdf > 0.0)) continue;
    ++arrived;
    if (!(luminance(radianceFlags.rgb) > 0.0)) continue;  // dark: counted, not batched
    ++lit;
    if (batched >= GUIDING_MAX_SAMPLES) continue;
    vec3 diffuse, specular;
    float brdfPdfValue;
    brdfEvaluate(m, woLocal, wiLocal, diffuse, specular, brdfPdfValue);
    weights[batched] = luminance(radianceFlags.rgb * (diffuse + specular)) / pdf;
    squarePoints[batched] = hemisphereToSquareEqualArea(wiLocal);
    brdfPdfs[batched] = brdfPdfValue;
    sourcePdfs[batched] = pdf;
    ++batched;
  }
  // A batch of only dark samples is one dark sample standing for all of them.
  if (batched == 0u && arrived > 0u) {
    sourcePdfs[0] = 1.0;
    batched = 1u;
  }
  count = batched;
  float batchSamples = guidingBatchSamples(batched, lit, arrived);
  if (pc.rule == 1u) {  // stepwise
    GuidingTraining training = guidingTrainingOf(pc, batchSamples);
    guidingMixtureStep(lobes, squarePoints, weights, brdfPdfs, sourcePdfs, count, training);
  } else {
    // The paper's rule is for one lobe (MixtureTrain.cpp refuses it with more).
    lobes[0] = guidingEmStep(lobes[0], squarePoints, weights, brdfPdfs, count, pc.kMax,
                             pc.emIterations);
  }
  // Robustness where the BRDF is peaked: one Gaussian cannot hold both a glossy reflection
  // and the light around it, and the BRDF share is what covers whatever the lobe misses.
  if (m.roughness < pc.glossyRoughness) {
    float total = 0.0;
    for (int j = 0; j < GUIDING_LOBES; ++j) total += lobes[j].extra.y;
    if (total > pc.glossyMaxWeight) {
      for (int j = 0; j < GUIDING_LOBES; ++j) lobes[j].extra.y *= pc.glossyMaxWeight / total;
    }
  }
}

#endif  // GUIDEGRAPH_MIXTURE_TRAINING_GLSL
