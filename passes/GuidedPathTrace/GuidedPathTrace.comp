#version 460
// One path per pixel from the G-buffer's first hit: BSDF sampling with next-event estimation
// and MIS (power heuristic), Russian roulette, and the first bounce's VPL for guiding.
//
// Glass (common/bsdf.glsl's transmissive lobe) is never guided, as Derevyannykh et al. 2022 do
// for transparent materials: the mixture's Gaussians live on the upper hemisphere's square,
// and transmitted light arrives from below. A pixel whose first hit transmits samples the BSDF
// only (pi treated as 0) and writes no VPL, so neither its own lobes nor its neighbours' learn
// from directions through glass; a vertex after it that transmits ignores the world guide and
// gives it no sample. Smooth glass is a delta: next-event estimation cannot reach through it
// (shadow rays stop at glass too), light behind it arrives by BSDF sampling alone, with MIS
// weight 1 (an infinite pdf) at the emitter.
#include "common/bsdf.glsl"
#include "common/frame.glsl"
#include "common/guiding.glsl"
#include "common/random.glsl"
#include "common/scene_lights.glsl"
#include "common/vpl.glsl"
#ifdef WORLD_GUIDING
#include "common/world_guide.glsl"
#endif

layout(local_size_x = 8, local_size_y = 8) in;

layout(binding = 0, rgba32f) uniform readonly image2D posW;
layout(binding = 1, rgba32f) uniform readonly image2D normW;
layout(binding = 2, rgba32f) uniform readonly image2D faceNormalW;
layout(binding = 3, rgba16f) uniform readonly image2D baseColor;
layout(binding = 4, rgba16f) uniform readonly image2D specRough;
layout(binding = 5, rgba16f) uniform readonly image2D emissive;
layout(binding = 6, rgba32f) uniform writeonly image2D color;
layout(binding = 7, rgba32f) uniform writeonly image2D diffuseIllumination;
layout(binding = 8, rgba32f) uniform writeonly image2D specularIllumination;
layout(binding = 9, rgba16f) uniform writeonly image2D diffuseAlbedo;
layout(binding = 10, rgba16f) uniform writeonly image2D specularAlbedo;

layout(binding = 11, std430) writeonly buffer Vpls { Vpl v[]; } vpl;
#ifdef GUIDED_FIRST_BOUNCE
// Γ, reprojected into this frame (nearest texel: the pixel's own).
layout(binding = 12, rgba32f) uniform readonly GUIDING_IMAGE mixtureMoments;
layout(binding = 13, rgba32f) uniform readonly GUIDING_IMAGE mixtureState;
#endif
#ifdef UNIFORM_FIRST_BOUNCE
// The bench-ceiling's probe, three vec4 per pixel, so that any first-bounce density's MIS
// weights can be recomputed afterwards (luminances of brdf cos times radiance, per unit solid
// angle; square points in the pixel's equal-area square):
//   [0] the bounce's point (u, v), what reaches x along it beyond the first segment's emission
//       (-1: background), the BRDF's pdf there;
//   [1] the first segment's emission, unweighted, and its light-sampling pdf (0: never light
//       sampled), the next-event sample's point (u, v);
//   [2] the next-event sample's unweighted value (brdf cos Le / pdf), its light pdf (-1: a delta
//       light), the BRDF's pdf in its direction, 0.
layout(binding = 14, std430) writeonly buffer Probes { vec4 p[]; } probe;
bool probeRecording = false;  // set around the first hit's next-event estimation
vec4 probeLight = vec4(0.0, 0.0, 0.5, 0.5);
float probeLightBrdfPdf = 0.0;
#endif

#ifdef WORLD_GUIDING
// The world-space guide: last frame's cells (WorldGuide's, through a history edge), sampled at
// every vertex after the first hit; and this frame's samples for it, WORLD_SAMPLES_PER_PIXEL
// per pixel (the first hit's and the next vertices' directions with what came back).
layout(binding = 15, std430) readonly buffer WorldCells {
  WorldGuideHeader header;
  WorldCell cells[];
} worldCells;
layout(binding = 16, std430) writeonly buffer WorldSamples { WorldSample s[]; } worldSamples;
#endif

layout(push_constant) uniform Constants {
  uint maxBounces;      // surface interactions after the first hit
  uint rouletteDepth;   // bounces before Russian roulette may end a path
  float clamp;  // 0: off
  float guidingMinRoughness;  // below it the first bounce samples the BRDF only
  uint vplMisWeighted;  // 1: the VPL's Li counts emission found by the first bounce MIS-weighted
  float worldGlossyRoughness;  // below it a world cell's pi is capped by worldGlossyMaxWeight
  float worldGlossyMaxWeight;
  float guidingOffWeight;  // a learned pi at most this: the pixel or cell is traced unguided
} pc;

BrdfParams brdfOf(vec3 baseRgb, float metallic, float specular, float roughness) {
  BrdfParams m;
  m.baseColor = baseRgb;
  m.metallic = metallic;
  m.roughness = roughness;
  m.specular = specular;
  return m;
}

// Offsets a ray origin off the surface along the geometric normal, on the side of `dir`.
vec3 offsetOrigin(vec3 p, vec3 ng, vec3 dir) {
  float scale = max(max(abs(p.x), abs(p.y)), max(abs(p.z), 1.0));
  return p + ng * (dot(ng, dir) > 0.0 ? 1.0 : -1.0) * kRayEpsilon * scale;
}

// How a surface samples its scattering direction: the BRDF (every bounce but perhaps the
// first), the learned mixture, or uniformly (the bench-ceiling's probe).
const uint STRATEGY_BRDF = 0u;
const uint STRATEGY_GUIDED = 1u;
const uint STRATEGY_UNIFORM = 2u;
struct Strategy {
  uint kind;
  GuidingLobe lobes[GUIDING_LOBES];  // STRATEGY_GUIDED only
  mat3 lobeFromLocal;  // the lobes' hemisphere frame from the shading frame (world cells')
};

Strategy brdfStrategy() {
  Strategy s;
  s.kind = STRATEGY_BRDF;
  s.lobeFromLocal = mat3(1.0);
  for (int j = 0; j < GUIDING_LOBES; ++j) {
    s.lobes[j].mean = vec2(0.5);
    s.lobes[j].covariance = vec3(1.0, 0.0, 1.0);
    s.lobes[j].weight = 0.0;
  }
  return s;
}

// The density with which the strategy samples a direction (what MIS weighs against). Guided
// and uniform strategies are only ever given opaque surfaces.
float scatterPdf(Strategy st, BsdfParams m, vec3 woLocal, vec3 wiLocal) {
  if (st.kind == STRATEGY_UNIFORM) return wiLocal.z > 0.0 ? INV_TWO_PI : 0.0;
  if (st.kind == STRATEGY_GUIDED) {
    return guidedMixturePdf(st.lobes, m.brdf, woLocal, wiLocal, st.lobeFromLocal);
  }
  return bsdfPdf(m, woLocal, wiLocal);
}

// Whether a direction leaves on the side its local z claims: above the geometric normal for
// reflection, below it for transmission. Where the shading normal disagrees, light would leak
// through the surface (or reflect off its inside), so such directions carry nothing.
bool leavesOnItsSide(vec3 direction, vec3 geometricNormal, float localZ) {
  float side = dot(direction, geometricNormal);
  return localZ > 0.0 ? side > 0.0 : (localZ < 0.0 && side < 0.0);
}

// Direct light at a surface by one light sample, MIS-weighted against the scattering strategy.
// Returns f cos Le / pdf (times the MIS weight); diffuse and specular parts separately.
void directLight(Surface s, BsdfParams m, Strategy strategy, vec3 woLocal, vec3 t, vec3 b,
                 inout Rng rng, out vec3 diffuse, out vec3 specular) {
  diffuse = vec3(0.0);
  specular = vec3(0.0);
  vec4 u = vec4(rngNext(rng), rngNext(rng), rngNext(rng), rngNext(rng));
  LightSample ls = sampleLight(s.position, u);
  if (!(ls.pdf > 0.0)) return;
  vec3 wiLocal = toLocal(ls.direction, t, b, s.shadingNormal);
  // Only a transmissive surface sees lights behind it.
  if (!leavesOnItsSide(ls.direction, s.geometricNormal, wiLocal.z)) return;
  if (wiLocal.z < 0.0 && !bsdfTransmits(m)) return;
  vec3 fd, fs;
  float bsdfPdfValue;
  bsdfEvaluate(m, woLocal, wiLocal, fd, fs, bsdfPdfValue);
  if (all(equal(fd + fs, vec3(0.0)))) return;
  vec3 origin = offsetOrigin(s.position, s.geometricNormal, ls.direction);
  float tMax = ls.distance == kInfinity ? kInfinity : ls.distance * (1.0 - 1e-3);
  if (occluded(origin, ls.direction, tMax)) return;
#ifdef UNIFORM_FIRST_BOUNCE
  if (probeRecording) {
    probeLight = vec4(luminance((fd + fs) * ls.radiance) / ls.pdf, ls.delta ? -1.0 : ls.pdf,
                      hemisphereToSquareEqualArea(wiLocal));
    probeLightBrdfPdf = bsdfPdfValue;
  }
#endif
  float weight = ls.delta ? 1.0 : powerHeuristic(ls.pdf, scatterPdf(strategy, m, woLocal, wiLocal));
  vec3 scale = ls.radiance * (weight / ls.pdf);
  diffuse = fd * scale;
  specular = fs * scale;
}

// Samples one scattering direction from the strategy: the mixture's, or the BSDF's own.
// Returns false for a null sample; `weight` is f cos / pdf. A delta sample (smooth glass) has
// the probability of its event as pdf: MIS must treat its density as infinite.
bool sampleScatter(Strategy st, BsdfParams m, vec3 woLocal, vec3 u, out vec3 wiLocal,
                   out float pdf, out vec3 weight, out bool guided, out bool delta) {
  guided = false;
  delta = false;
  if (st.kind != STRATEGY_GUIDED) return bsdfSample(m, woLocal, u, wiLocal, pdf, weight, delta);
  weight = vec3(0.0);
  if (!sampleGuidedMixture(st.lobes, m.brdf, woLocal, u, st.lobeFromLocal, wiLocal, pdf,
                           guided))
    return false;
  weight = brdfEvalCos(m.brdf, woLocal, wiLocal) / pdf;
  return true;
}

#ifdef WORLD_GUIDING
// The world cell's strategy at a vertex after the first hit, or the BRDF's where no trained
// cell holds it (or the material is too smooth for a square Gaussian to describe).
Strategy worldStrategy(Surface s, BsdfParams m, vec3 t, vec3 b) {
  Strategy st = brdfStrategy();
  WorldGuideHeader h = worldCells.header;
  if (!worldGuideValid(h) || m.brdf.roughness < pc.guidingMinRoughness || bsdfTransmits(m))
    return st;
  uint side = h.info.y;
  uint bin = worldNormalBin(s.geometricNormal, side);
  uvec2 key = worldCellKey(s.position, bin, h);
  for (uint k = 0u; k < h.info.z; ++k) {
    uint at = (key.y + k) % h.info.x;
    if (worldCells.cells[at].keyAge.x != key.x) continue;
    GuidingState state = GuidingState(worldCells.cells[at].moments, worldCells.cells[at].extra);
    if (!guidingStateFinite(state) || state.extra.z < 1.0) return st;
    GuidingLobe lobe = lobeOf(state);
    if (!(lobe.weight > pc.guidingOffWeight && lobe.weight <= 1.0)) return st;
    // A cell is shared by every material in it and learns the light arriving, not the BRDF's
    // product with it: where the BRDF is peaked the product follows the BRDF, which then keeps
    // the larger share (as MixtureTrain's glossyMaxWeight does for the first bounce).
    if (m.brdf.roughness < pc.worldGlossyRoughness)
      lobe.weight = min(lobe.weight, pc.worldGlossyMaxWeight);
    st.kind = STRATEGY_GUIDED;
    st.lobes = guidingSingleLobe(lobe);
    st.lobeFromLocal = transpose(worldCellFrame(bin, side)) * mat3(t, b, s.shadingNormal);
    return st;
  }
  return st;
}

// A path vertex's sample for the world guide, completed when the path ends: what came back
// along the direction is the radiance gathered since, over the throughput before it.
struct PendingWorldSample {
  WorldSample record;
  vec3 gatheredBefore;  // li when the direction was sampled
  vec3 scale;           // turns what li gathered since into f cos Li / pdf at the vertex
};

PendingWorldSample pendingWorldSample(vec3 position, vec3 normal, vec3 direction,
                                      float brdfPdfValue, float pdf, vec3 li, vec3 scale) {
  PendingWorldSample p;
  p.record.positionNormal = vec4(position, packDirection(normal));
  p.record.directionWeight = vec4(packDirection(direction), 0.0, brdfPdfValue, pdf);
  p.gatheredBefore = li;
  p.scale = scale;
  return p;
}

// 1 / beta per channel (0 where a channel carries nothing).
vec3 inverseThroughput(vec3 beta) {
  return vec3(beta.r > 0.0 ? 1.0 / beta.r : 0.0, beta.g > 0.0 ? 1.0 / beta.g : 0.0,
              beta.b > 0.0 ? 1.0 / beta.b : 0.0);
}

WorldSample completedWorldSample(PendingWorldSample p, vec3 li) {
  float w = luminance(max(li - p.gatheredBefore, vec3(0.0)) * p.scale);
  WorldSample s = p.record;
  s.directionWeight.y = isFiniteFloat(w) ? w : 0.0;
  if (!isFiniteFloat(w)) s.directionWeight.w = 0.0;
  return s;
}
#endif

vec3 clampContribution(vec3 c) {
  if (!isFiniteVec(c)) return vec3(0.0);
  if (pc.clamp > 0.0) {
    float m = max(c.r, max(c.g, c.b));
    if (m > pc.clamp) c *= pc.clamp / m;
  }
  return c;
}

void main() {
  ivec2 pixel = ivec2(gl_GlobalInvocationID.xy);
  uvec2 size = frameData.frameInfo.xy;
  if (any(greaterThanEqual(uvec2(pixel), size))) return;
  uint pixelIndex = uint(pixel.y) * size.x + uint(pixel.x);
  Rng rng = rngInit(uvec2(pixel), frameData.frameInfo.z, frameData.frameInfo.w);

  Vpl firstVpl;
  firstVpl.positionPdf = vec4(0.0);
  firstVpl.radianceFlags = vec4(0.0);
  firstVpl.normalPdf = vec4(0.0);
#ifdef WORLD_GUIDING
  // Vertices whose sample is still travelling; the rest of the pixel's slots stay empty.
  PendingWorldSample pending[WORLD_SAMPLES_PER_PIXEL];
  uint pendingCount = 0u;
  for (uint i = 0u; i < WORLD_SAMPLES_PER_PIXEL; ++i)
    worldSamples.s[WORLD_SAMPLES_PER_PIXEL * pixelIndex + i] = WorldSample(vec4(0.0), vec4(0.0));
#endif

  vec4 position = imageLoad(posW, pixel);
  if (position.w == 0.0) {
    // Background: what the camera sees of the sky.
    vec3 sky = clampContribution(escapedRadiance(cameraRayDirection(vec2(pixel) + 0.5)));
    imageStore(color, pixel, vec4(sky, 1.0));
    imageStore(diffuseIllumination, pixel, vec4(sky, 1.0));
    imageStore(specularIllumination, pixel, vec4(0.0, 0.0, 0.0, 1.0));
    imageStore(diffuseAlbedo, pixel, vec4(1.0));
    imageStore(specularAlbedo, pixel, vec4(0.0));
    vpl.v[pixelIndex] = firstVpl;
#ifdef UNIFORM_FIRST_BOUNCE
    probe.p[3u * pixelIndex] = vec4(0.0, 0.0, -1.0, 0.0);
    probe.p[3u * pixelIndex + 1u] = vec4(0.0);
    probe.p[3u * pixelIndex + 2u] = vec4(0.0);
#endif
    return;
  }

  // The first hit as the G-buffer saw it.
  Surface s;
  s.position = position.xyz;
  s.shadingNormal = normalize(imageLoad(normW, pixel).xyz);
  s.geometricNormal = normalize(imageLoad(faceNormalW, pixel).xyz);
  vec4 bm = imageLoad(baseColor, pixel);
  vec4 sr = imageLoad(specRough, pixel);
  BrdfParams m = brdfOf(bm.rgb, bm.a, sr.x, sr.y);
  BsdfParams firstBsdf = bsdfOf(m, sr.z, sr.w);
  bool firstTransmits = bsdfTransmits(firstBsdf);
  vec3 firstEmission = imageLoad(emissive, pixel).rgb;
  vec3 viewDir = normalize(s.position - frameData.cameraPosition.xyz);

  // Albedos used to demodulate the illumination (SVGF remodulates with the same values).
  vec3 firstDiffuseAlbedo = m.baseColor * (1.0 - m.metallic);
  vec3 firstSpecularAlbedo = mix(vec3(0.04 * m.specular), m.baseColor, m.metallic);
  // Glass passes its tint through: transmitted light is demodulated by it, and the diffuse
  // lobe keeps (1 - metallic) (1 - transmission) of the base colour (common/bsdf.glsl).
  firstSpecularAlbedo = mix(firstSpecularAlbedo, m.baseColor, bsdfGlassWeight(firstBsdf));
  firstDiffuseAlbedo *= 1.0 - clamp(firstBsdf.transmission, 0.0, 1.0);
  firstDiffuseAlbedo = max(firstDiffuseAlbedo, vec3(1e-3));
  firstSpecularAlbedo = max(firstSpecularAlbedo, vec3(1e-3));

  vec3 diffuseLight = vec3(0.0), specularLight = vec3(0.0);
  vec3 t, b;
  orthonormalBasis(s.shadingNormal, t, b);
  // Grazing or back-facing shading normals: keep the estimator defined.
  vec3 woLocal = toLocal(-viewDir, t, b, s.shadingNormal);
  woLocal = normalize(vec3(woLocal.xy, max(woLocal.z, 1e-4)));

  // The first bounce's strategy: the learned mixture once this pixel's state has trained an
  // epoch and the material is rough enough for a square Gaussian to describe, else the BRDF.
  Strategy strategy = brdfStrategy();
#ifdef GUIDED_FIRST_BOUNCE
  if (m.roughness >= pc.guidingMinRoughness && !firstTransmits) {
    bool usable = true;
    float total = 0.0;
    for (int j = 0; j < GUIDING_LOBES; ++j) {
      GuidingState state = GuidingState(imageLoad(mixtureMoments, GUIDING_TEXEL(pixel, j)),
                                        imageLoad(mixtureState, GUIDING_TEXEL(pixel, j)));
      usable = usable && guidingStateFinite(state) && state.extra.z >= 1.0;
      strategy.lobes[j] = lobeOf(state);
      total += strategy.lobes[j].weight;
    }
    // Where training drove pi to its floor the guide removes next to no variance, less than
    // its cost (evaluating the mixture at every light sample): such pixels trace unguided. The
    // choice is made from Γ before the frame's samples, so each pixel's estimator stays an
    // unbiased one (docs/guiding.md, "Guiding that never loses").
    if (usable && total > max(pc.guidingOffWeight, 0.0) && total <= 1.0)
      strategy.kind = STRATEGY_GUIDED;
    else strategy = brdfStrategy();
  }
#endif
#ifdef UNIFORM_FIRST_BOUNCE
  strategy.kind = STRATEGY_UNIFORM;
#endif
  // Next-event estimation at the first hit.
  {
    vec3 d, sp;
#ifdef UNIFORM_FIRST_BOUNCE
    probeRecording = true;
#endif
    directLight(s, firstBsdf, strategy, woLocal, t, b, rng, d, sp);
#ifdef UNIFORM_FIRST_BOUNCE
    probeRecording = false;
#endif
    diffuseLight += clampContribution(d);
    specularLight += clampContribution(sp);
  }

  vec3 u3 = vec3(rngNext(rng), rngNext(rng), rngNext(rng));
  vec3 wiLocal;
  float pdf;
  bool brdfSampled = true;
  bool sampled;
  bool firstDelta = false;  // smooth glass: firstDeltaWeight is f cos / pdf of the event
  vec3 firstDeltaWeight = vec3(0.0);
#ifdef UNIFORM_FIRST_BOUNCE
  // Uniform over the equal-area square (the bench-ceiling's probe): density 1 / (2 pi).
  brdfSampled = false;
  wiLocal = squareToHemisphereEqualArea(u3.xy);
  pdf = INV_TWO_PI;
  sampled = wiLocal.z > 0.0;
#else
  {
    bool guided;
    sampled = sampleScatter(strategy, firstBsdf, woLocal, u3, wiLocal, pdf, firstDeltaWeight,
                            guided, firstDelta);
    brdfSampled = !guided;
  }
#endif
  vec3 firstDiffuseWeight = vec3(0.0), firstSpecularWeight = vec3(0.0);
  if (sampled && firstDelta) {
    firstSpecularWeight = firstDeltaWeight;
  } else if (sampled && pdf > 0.0) {
    vec3 fd, fs;
    float ignoredPdf;
    bsdfEvaluate(firstBsdf, woLocal, wiLocal, fd, fs, ignoredPdf);
    firstDiffuseWeight = fd / pdf;
    firstSpecularWeight = fs / pdf;
  }
  vec3 direction = toWorld(wiLocal, t, b, s.shadingNormal);
  bool alive = sampled && pdf > 0.0 && leavesOnItsSide(direction, s.geometricNormal, wiLocal.z);

  // Li(x, wi): radiance arriving at the first hit along the sampled direction, traced with
  // throughput `beta` relative to x. Every estimate of it reaches the pixel through the first
  // sample's lobe weights. The first segment's emission enters Li unweighted (the mixture
  // learns what arrives) but the pixel MIS-weighted (NEE at x estimated the rest).
  vec3 li = vec3(0.0);
  vec3 beta = vec3(1.0);
  float previousPdf = firstDelta ? kInfinity : pdf;
  vec3 origin = offsetOrigin(s.position, s.geometricNormal, direction);
#ifdef UNIFORM_FIRST_BOUNCE
  vec3 probeEmission = vec3(0.0), probeFirstTerm = vec3(0.0);
  float probeEmissionPdf = 0.0;
#endif
  if (alive) {
#ifdef WORLD_GUIDING
    if (!firstTransmits) {
      pending[pendingCount++] = pendingWorldSample(
          s.position, s.geometricNormal, direction, brdfPdf(m, woLocal, wiLocal), pdf,
          vec3(0.0), firstDiffuseWeight + firstSpecularWeight);
    }
#endif
    firstVpl.positionPdf.w = strategy.kind != STRATEGY_BRDF ? brdfPdf(m, woLocal, wiLocal) : pdf;
    firstVpl.normalPdf.w = pdf;
    uint flags = firstTransmits ? 0u : VPL_VALID | (brdfSampled ? VPL_BRDF_SAMPLED : 0u);
    for (uint bounce = 0u; bounce < pc.maxBounces; ++bounce) {
      Hit hit;
      bool hitSomething = traceScene(origin, direction, kInfinity, false, hit);
      vec3 arriving;
      float misWeight;
      Surface hs;
      if (!hitSomething) {
        arriving = escapedRadiance(direction);
        misWeight = powerHeuristic(previousPdf, escapedLightPdf(direction));
        if (bounce == 0u) {
          firstVpl.positionPdf.xyz = direction;
          flags |= VPL_ESCAPED;
        }
      } else {
        hs = surfaceAt(hit, direction);
        // Absorbed inside glass on the way (Beer-Lambert): the segment ended at a back face.
        vec3 segment = segmentTransmittance(hs, hit.t);
        beta *= segment;
        arriving = emittedRadiance(hs);
        misWeight = 1.0;
#ifdef HAS_EMISSIVE_TRIANGLES
        if (any(greaterThan(arriving, vec3(0.0)))) {
          float cosLight = dot(hs.geometricNormal, -direction);
          misWeight = powerHeuristic(previousPdf, emissiveLightPdf(hit.triangle, hit.t * hit.t, cosLight));
        }
#endif
        if (bounce == 0u) {
          firstVpl.positionPdf.xyz = hs.position;
          firstVpl.normalPdf.xyz = hs.geometricNormal;
        }
      }
      vec3 toPixel = clampContribution(beta * arriving * misWeight);
      // Unweighted, the VPL holds all that arrives; MIS-weighted, only what this strategy
      // contributes to the pixel (emission NEE at x also finds weighs less).
      // (At the first segment beta is only what glass on the way absorbed.)
      li += bounce == 0u && pc.vplMisWeighted == 0u ? beta * arriving : toPixel;
#ifdef UNIFORM_FIRST_BOUNCE
      if (bounce == 0u) {
        // The emission unweighted and how light sampling finds it (0: never, MIS weight 1).
        probeEmission = arriving;
        probeEmissionPdf = hitSomething ? 0.0 : escapedLightPdf(direction);
#ifdef HAS_EMISSIVE_TRIANGLES
        if (hitSomething && any(greaterThan(arriving, vec3(0.0))))
          probeEmissionPdf = emissiveLightPdf(hit.triangle, hit.t * hit.t,
                                              dot(hs.geometricNormal, -direction));
#endif
        probeFirstTerm = pc.vplMisWeighted == 0u ? beta * arriving : toPixel;
      }
#endif
      diffuseLight += clampContribution(firstDiffuseWeight * toPixel);
      specularLight += clampContribution(firstSpecularWeight * toPixel);
      if (!hitSomething || bounce + 1u >= pc.maxBounces) break;

      BsdfParams hm = bsdfOf(brdfOf(hs.baseColor, hs.metallic, hs.specular, hs.roughness),
                             hs.transmission, hs.eta);
      vec3 ht, hb;
      orthonormalBasis(hs.shadingNormal, ht, hb);
      vec3 hwo = normalize(vec3(toLocal(-direction, ht, hb, hs.shadingNormal).xy,
                                max(dot(-direction, hs.shadingNormal), 1e-4)));
      Strategy vertexStrategy = brdfStrategy();
#ifdef WORLD_GUIDING
      vertexStrategy = worldStrategy(hs, hm, ht, hb);
#endif
      vec3 d, sp;
      directLight(hs, hm, vertexStrategy, hwo, ht, hb, rng, d, sp);
      vec3 direct = clampContribution(beta * (d + sp));
      li += direct;
      diffuseLight += clampContribution(firstDiffuseWeight * direct);
      specularLight += clampContribution(firstSpecularWeight * direct);

      vec3 hu = vec3(rngNext(rng), rngNext(rng), rngNext(rng));
      vec3 hwi;
      float hpdf;
      vec3 hweight;
      bool hguided, hdelta;
      if (!sampleScatter(vertexStrategy, hm, hwo, hu, hwi, hpdf, hweight, hguided, hdelta) ||
          !(hpdf > 0.0)) {
        break;
      }
      direction = toWorld(hwi, ht, hb, hs.shadingNormal);
      if (!leavesOnItsSide(direction, hs.geometricNormal, hwi.z)) break;
#ifdef WORLD_GUIDING
      if (pendingCount < WORLD_SAMPLES_PER_PIXEL && !bsdfTransmits(hm)) {
        pending[pendingCount++] =
            pendingWorldSample(hs.position, hs.geometricNormal, direction,
                               brdfPdf(hm.brdf, hwo, hwi), hpdf, li, inverseThroughput(beta));
      }
#endif
      beta *= hweight;
      previousPdf = hdelta ? kInfinity : hpdf;
      if (bounce + 1u >= pc.rouletteDepth) {
        float survive = clamp(max(beta.r, max(beta.g, beta.b)), 0.05, 1.0);
        if (rngNext(rng) >= survive) break;
        beta /= survive;
      }
      if (!isFiniteVec(beta)) break;
      origin = offsetOrigin(hs.position, hs.geometricNormal, direction);
    }
    firstVpl.radianceFlags = vec4(isFiniteVec(li) ? li : vec3(0.0), uintBitsToFloat(flags));
#ifdef WORLD_GUIDING
    for (uint i = 0u; i < pendingCount; ++i) {
      worldSamples.s[WORLD_SAMPLES_PER_PIXEL * pixelIndex + i] =
          completedWorldSample(pending[i], isFiniteVec(li) ? li : vec3(0.0));
    }
#endif
  }
#ifdef UNIFORM_FIRST_BOUNCE
  {
    // A direction below the surface is a sample whose value is 0.
    vec3 fr = brdfEvalCos(m, woLocal, wiLocal);
    vec3 rest = alive && isFiniteVec(li - probeFirstTerm) ? li - probeFirstTerm : vec3(0.0);
    vec3 emission = alive && isFiniteVec(probeEmission) ? probeEmission : vec3(0.0);
    float light = isFiniteFloat(probeLight.x) ? max(probeLight.x, 0.0) : 0.0;
    probe.p[3u * pixelIndex] = vec4(hemisphereToSquareEqualArea(wiLocal),
                                     max(luminance(rest * fr), 0.0), brdfPdf(m, woLocal, wiLocal));
    probe.p[3u * pixelIndex + 1u] =
        vec4(max(luminance(emission * fr), 0.0), probeEmissionPdf, probeLight.zw);
    probe.p[3u * pixelIndex + 2u] = vec4(light, probeLight.y, probeLightBrdfPdf, 0.0);
  }
#endif

  vec3 radiance = firstEmission + diffuseLight + specularLight;
  imageStore(color, pixel, vec4(isFiniteVec(radiance) ? radiance : vec3(0.0), 1.0));
  imageStore(diffuseIllumination, pixel, vec4(diffuseLight / firstDiffuseAlbedo, 1.0));
  imageStore(specularIllumination, pixel, vec4(specularLight / firstSpecularAlbedo, 1.0));
  imageStore(diffuseAlbedo, pixel, vec4(firstDiffuseAlbedo, 1.0));
  imageStore(specularAlbedo, pixel, vec4(firstSpecularAlbedo, 1.0));
  vpl.v[pixelIndex] = firstVpl;
}
