#version 460
// One online-EM step per pixel (the paper's training pass). A workgroup preloads the VPLs of
// its tile and an apron into shared memory (on GPUs: see MIXTURE_PRELOAD); each pixel trains on its own VPL and N - 1
// others from its 5x5 window, N = (1 - min(k / kMax, 1)) * 15 + 5, or (window 7 or 9, beyond
// the paper) on up to 25 of its wider window's VPLs that carry light. A neighbour's VPL is
// re-targeted: the direction from this pixel's x to its hit y, weighted by this pixel's target
// luminance(Li fr cos) over the density with which that direction was generated, converted to
// solid angle at x. Only BRDF-sampled VPLs train (unless the ablation says otherwise). Every
// neighbour trains, whatever surface it shows: keeping only those on x's surface (bench-
// ceiling's pooling rule) measured worse, fewer samples costing more than mismatched ones
// (docs/guiding.md).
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
layout(local_size_x = TILE, local_size_y = TILE) in;

layout(binding = 0, rgba32f) uniform readonly image2D posW;
layout(binding = 1, rgba32f) uniform readonly image2D normW;
layout(binding = 2, rgba16f) uniform readonly image2D baseColor;
layout(binding = 3, rgba16f) uniform readonly image2D specRough;
layout(binding = 4, rgba32f) uniform readonly GUIDING_IMAGE moments;
layout(binding = 5, rgba32f) uniform readonly GUIDING_IMAGE state;
layout(binding = 6, std430) readonly buffer Vpls { Vpl v[]; } vpl;
layout(binding = 7, rgba32f) uniform writeonly GUIDING_IMAGE mixtureMoments;
layout(binding = 8, rgba32f) uniform writeonly GUIDING_IMAGE mixtureState;

// Named as MixtureTrain's parameters, which fill them (ShaderProgram::setConstants).
layout(push_constant) uniform Constants {
  float kMax;          // epochs after which alpha and N stop changing (10)
  uint fixedSamples;   // 0: the adaptive N; otherwise this many VPLs per pixel
  uint neighbours;     // 1: the 5x5 window; 0: own VPL only
  uint allSamples;     // 1: train on guided samples too (the paper's rejected alternative)
  uint emIterations;   // E and M steps per frame on the batch (1: the paper)
  float glossyRoughness;  // below it the material's BRDF is peaked...
  float glossyMaxWeight;  // ...and pi stays below this
  uint rule;              // the schema's choice: 0 the paper's alpha = 0.7^k blend, 1 stepwise EM
  uint interval;          // each tile trains in one frame of this many (1: every frame)
  GUIDING_TRAINING_CONSTANTS  // the stepwise rule's (guiding.glsl)
} pc;

// The window's VPLs are read either from shared memory, preloaded once per workgroup (the
// paper's; MIXTURE_PRELOAD, what GPUs want), or straight from the VPL buffer and posW (what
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
    Vpl record = vpl.v[uint(p.y) * uint(size.x) + uint(p.x)];
    sharedHit[i] = record.positionPdf;
    sharedRadiance[i] = record.radianceFlags;
    sharedNormal[i] = record.normalPdf;
    sharedSource[i] = imageLoad(posW, p).xyz;
  }
}

uint windowSlot(ivec2 pixel, ivec2 offset, ivec2 size) {
  ivec2 local = ivec2(gl_LocalInvocationID.xy) + APRON + offset;
  return uint(local.y * SPAN + local.x);
}
vec4 windowRadiance(uint slot) { return sharedRadiance[slot]; }
vec4 windowHit(uint slot) { return sharedHit[slot]; }
vec4 windowNormal(uint slot) { return sharedNormal[slot]; }
vec3 windowSource(uint slot, ivec2 size) { return sharedSource[slot]; }
#else
const uint kOutsideImage = 0xffffffffu;
uint windowSlot(ivec2 pixel, ivec2 offset, ivec2 size) {
  ivec2 p = pixel + offset;
  if (any(lessThan(p, ivec2(0))) || any(greaterThanEqual(p, size))) return kOutsideImage;
  return uint(p.y) * uint(size.x) + uint(p.x);
}
vec4 windowRadiance(uint slot) {
  return slot == kOutsideImage ? vec4(0.0) : vpl.v[slot].radianceFlags;  // flags 0: skipped
}
vec4 windowHit(uint slot) { return vpl.v[slot].positionPdf; }
vec4 windowNormal(uint slot) { return vpl.v[slot].normalPdf; }
vec3 windowSource(uint slot, ivec2 size) {
  return imageLoad(posW, ivec2(slot % uint(size.x), slot / uint(size.x))).xyz;
}
#endif

// The pixel's reprojected lobes; false when one of them is not finite.
bool loadLobes(ivec2 pixel, out GuidingState lobes[GUIDING_LOBES]) {
  bool finite = true;
  for (int j = 0; j < GUIDING_LOBES; ++j) {
    lobes[j] = GuidingState(imageLoad(moments, GUIDING_TEXEL(pixel, j)),
                            imageLoad(state, GUIDING_TEXEL(pixel, j)));
    finite = finite && guidingStateFinite(lobes[j]);
  }
  return finite;
}

// Glass is never guided (GuidedPathTrace.comp): its lobes stay at the initial state, so a
// pixel that stops seeing glass starts from scratch rather than from a meaningless fit.
bool transmitsAt(ivec2 pixel, vec4 specRoughness) {
  return specRoughness.z * (1.0 - imageLoad(baseColor, pixel).a) > 0.0;
}

void store(ivec2 pixel, GuidingState lobes[GUIDING_LOBES]) {
  for (int j = 0; j < GUIDING_LOBES; ++j) {
    imageStore(mixtureMoments, GUIDING_TEXEL(pixel, j), lobes[j].moments);
    imageStore(mixtureState, GUIDING_TEXEL(pixel, j), lobes[j].extra);
  }
}

// Amortised training (interval > 1): a tile trains in one frame of `interval`, the tiles
// staggered so each frame trains about 1/interval of them, and otherwise passes its
// reprojected state on (but at glass, which keeps none). Whole workgroups skip, so no SIMD
// lane or GPU wave idles beside one that trains.
bool tileTrainsThisFrame() {
  if (pc.interval <= 1u) return true;
  uvec2 tile = gl_WorkGroupID.xy;
  return (tile.x + 3u * tile.y + frameData.frameInfo.z) % pc.interval == 0u;
}

void main() {
  ivec2 size = ivec2(frameData.frameInfo.xy);
  ivec2 pixel = ivec2(gl_GlobalInvocationID.xy);
  if (!tileTrainsThisFrame()) {  // uniform in the workgroup: before the barrier is allowed
    if (any(greaterThanEqual(pixel, size))) return;
    GuidingState kept[GUIDING_LOBES];
    if (!loadLobes(pixel, kept) || transmitsAt(pixel, imageLoad(specRough, pixel)))
      for (int j = 0; j < GUIDING_LOBES; ++j) kept[j] = guidingInitialState();
    store(pixel, kept);
    return;
  }
#ifdef MIXTURE_PRELOAD
  preload(ivec2(gl_WorkGroupID.xy) * TILE, size);
  barrier();
#endif

  if (any(greaterThanEqual(pixel, size))) return;
  GuidingState lobes[GUIDING_LOBES];
  bool finite = loadLobes(pixel, lobes);
  vec4 position = imageLoad(posW, pixel);
  vec4 sr = imageLoad(specRough, pixel);
  if (position.w == 0.0 || !finite || transmitsAt(pixel, sr)) {
    for (int j = 0; j < GUIDING_LOBES; ++j) lobes[j] = guidingInitialState();
    store(pixel, lobes);
    return;
  }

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
  Rng rng = rngInit(uvec2(pixel), frameData.frameInfo.z ^ 0x9e3779b9u, frameData.frameInfo.w);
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
    uint slot = windowSlot(pixel, offset, size);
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
      pdf = j == 0u ? sourcePdf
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
  store(pixel, lobes);
}
