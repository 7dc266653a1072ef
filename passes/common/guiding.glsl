// The paper's guiding distribution at a first hit: one 2D Gaussian over the Shirley-Chiu
// square of the shading hemisphere, mixed with the BRDF by a weight pi:
//   p(w) = pi * N(M^-1(w); mu, Sigma) / (2 pi) + (1 - pi) * p_brdf(w)
// (the equal-area lift M turns square densities into solid-angle ones by 1 / (2 pi)).
// The Gaussian is not truncated: a sample outside the square is a null sample that
// contributes nothing, which keeps the estimator unbiased (the accepted directions have
// exactly the density above).
#ifndef GUIDEGRAPH_GUIDING_GLSL
#define GUIDEGRAPH_GUIDING_GLSL

#include "common/brdf.glsl"

// Gaussian lobes per pixel (a compile-time choice; the paper's is 1). Γ then holds one layer
// of (E[X], E[Y], E[X^2], E[Y^2]) and (E[XY], pi_j, k, mean weight) per lobe.
#ifndef GUIDING_LOBES
#define GUIDING_LOBES 1
#endif
// Γ's images: one layer per lobe (an array texture when there are several).
#if GUIDING_LOBES > 1
#define GUIDING_IMAGE image2DArray
#define GUIDING_TEXEL(pixel, lobe) ivec3(pixel, lobe)
#else
#define GUIDING_IMAGE image2D
#define GUIDING_TEXEL(pixel, lobe) (pixel)
#endif

// Keeps degenerate lobes (all samples in one direction or on a line) invertible with a
// bounded density: the smallest variance is that of a ~1% wide lobe in the square.
const float GUIDING_MIN_VARIANCE = 1e-4;

struct GuidingLobe {
  vec2 mean;        // in the unit square
  vec3 covariance;  // xx, xy, yy
  float weight;     // pi, the mixing weight of the Gaussian
};

// The lobe from weighted moments (E[X], E[Y], E[X^2], E[Y^2]) and E[XY], regularised.
GuidingLobe lobeFromMoments(vec4 moments, float momentXY, float weight) {
  GuidingLobe lobe;
  lobe.mean = clamp(moments.xy, 0.0, 1.0);
  float xx = max(moments.z - lobe.mean.x * lobe.mean.x, 0.0) + GUIDING_MIN_VARIANCE;
  float yy = max(moments.w - lobe.mean.y * lobe.mean.y, 0.0) + GUIDING_MIN_VARIANCE;
  float xy = momentXY - lobe.mean.x * lobe.mean.y;
  // |correlation| <= 0.99 keeps the determinant positive whatever rounding did.
  float limit = 0.99 * sqrt(xx * yy);
  lobe.covariance = vec3(xx, clamp(xy, -limit, limit), yy);
  lobe.weight = clamp(weight, 0.0, 1.0);
  return lobe;
}

float gaussianSquarePdf(GuidingLobe lobe, vec2 x) {
  vec3 c = lobe.covariance;
  float det = c.x * c.z - c.y * c.y;
  if (!(det > 0.0)) return 0.0;
  vec2 d = x - lobe.mean;
  float q = (c.z * d.x * d.x - 2.0 * c.y * d.x * d.y + c.x * d.y * d.y) / det;
  return exp(-0.5 * q) / (TWO_PI * sqrt(det));
}

// Solid-angle density of the Gaussian component at a local direction (z = normal).
float guidingLobePdf(GuidingLobe lobe, vec3 wiLocal) {
  if (!(wiLocal.z > 0.0)) return 0.0;
  return gaussianSquarePdf(lobe, hemisphereToSquareEqualArea(wiLocal)) * INV_TWO_PI;
}

// Box-Muller for two N(0, 1), then the Cholesky factor of Sigma. Returns false for a null
// sample (outside the square).
bool sampleGuidingLobe(GuidingLobe lobe, vec2 u, out vec3 wiLocal) {
  float r = sqrt(-2.0 * log(max(1.0 - u.x, 1e-30)));
  vec2 z = r * vec2(cos(TWO_PI * u.y), sin(TWO_PI * u.y));
  float l11 = sqrt(lobe.covariance.x);
  float l21 = lobe.covariance.y / l11;
  float l22 = sqrt(max(lobe.covariance.z - l21 * l21, 0.0));
  vec2 x = lobe.mean + vec2(l11 * z.x, l21 * z.x + l22 * z.y);
  wiLocal = vec3(0.0, 0.0, 1.0);
  if (any(lessThan(x, vec2(0.0))) || any(greaterThan(x, vec2(1.0)))) return false;
  wiLocal = squareToHemisphereEqualArea(x);
  return wiLocal.z > 0.0;
}

// The mixture density used everywhere a guided sample's pdf is needed (MIS included), for
// K = GUIDING_LOBES lobes: sum_j pi_j N_j / (2 pi) + (1 - sum_j pi_j) p_brdf. The lobes live
// in their own hemisphere frame: `lobeFromLocal` turns the shading frame's directions (wo, wi)
// into it (the identity for the screen-space guide; a world-space cell has its own axis).
float guidedMixturePdf(GuidingLobe lobes[GUIDING_LOBES], BrdfParams m, vec3 wo, vec3 wi,
                       mat3 lobeFromLocal) {
  float pdf = 0.0, total = 0.0;
  vec3 wiLobe = lobeFromLocal * wi;
  for (uint j = 0u; j < GUIDING_LOBES; ++j) {
    pdf += lobes[j].weight * guidingLobePdf(lobes[j], wiLobe);
    total += lobes[j].weight;
  }
  return pdf + (1.0 - total) * brdfPdf(m, wo, wi);
}
float guidedMixturePdf(GuidingLobe lobes[GUIDING_LOBES], BrdfParams m, vec3 wo, vec3 wi) {
  return guidedMixturePdf(lobes, m, wo, wi, mat3(1.0));
}

// One sample of the mixture: u.z picks the component (lobe j with probability pi_j, else the
// BRDF). Returns false for a null sample. `guided` tells whether a lobe produced it.
bool sampleGuidedMixture(GuidingLobe lobes[GUIDING_LOBES], BrdfParams m, vec3 wo, vec3 u,
                         mat3 lobeFromLocal, out vec3 wi, out float pdf, out bool guided) {
  pdf = 0.0;
  guided = false;
  float cumulative = 0.0;
  for (uint j = 0u; j < GUIDING_LOBES; ++j) {
    cumulative += lobes[j].weight;
    if (!guided && u.z < cumulative) {
      guided = true;
      vec3 wiLobe;
      if (!sampleGuidingLobe(lobes[j], u.xy, wiLobe)) return false;
      wi = transpose(lobeFromLocal) * wiLobe;
      if (!(wi.z > 0.0)) return false;  // below the shading hemisphere: a null sample
    }
  }
  if (!guided) {
    // Reuse u.z's remainder for the BRDF's own lobe choice.
    float uz = (u.z - cumulative) / max(1.0 - cumulative, 1e-7);
    float brdfPdfValue;
    vec3 weight;
    if (!brdfSample(m, wo, vec3(u.xy, clamp(uz, 0.0, 0.99999994)), wi, brdfPdfValue, weight)) {
      return false;
    }
  }
  pdf = guidedMixturePdf(lobes, m, wo, wi, lobeFromLocal);
  return pdf > 0.0;
}
bool sampleGuidedMixture(GuidingLobe lobes[GUIDING_LOBES], BrdfParams m, vec3 wo, vec3 u,
                         out vec3 wi, out float pdf, out bool guided) {
  return sampleGuidedMixture(lobes, m, wo, u, mat3(1.0), wi, pdf, guided);
}

// The single-lobe forms (the other lobes, if any, weigh nothing).
GuidingLobe[GUIDING_LOBES] guidingSingleLobe(GuidingLobe lobe) {
  GuidingLobe lobes[GUIDING_LOBES];
  for (uint j = 0u; j < GUIDING_LOBES; ++j) {
    lobes[j] = lobe;
    lobes[j].weight = j == 0u ? lobe.weight : 0.0;
  }
  return lobes;
}
float guidedMixturePdf(GuidingLobe lobe, BrdfParams m, vec3 wo, vec3 wi) {
  return guidedMixturePdf(guidingSingleLobe(lobe), m, wo, wi);
}
bool sampleGuidedMixture(GuidingLobe lobe, BrdfParams m, vec3 wo, vec3 u, out vec3 wi,
                         out float pdf, out bool guided) {
  return sampleGuidedMixture(guidingSingleLobe(lobe), m, wo, u, wi, pdf, guided);
}

// ---- Online EM (Vorba et al. 2014, one lobe) -----------------------------------------------
// Γ per pixel, two vec4: (E[X], E[Y], E[X^2], E[Y^2]) and (E[XY], pi, k, unused), the moments
// weighted by the luminance of Li fr cos over the density the direction was generated with.
const float GUIDING_INITIAL_WEIGHT = 0.05;  // a new history's pi (the paper)
const float GUIDING_MIN_WEIGHT = 0.02;      // pi stays within these, so neither component
const float GUIDING_MAX_WEIGHT = 0.95;      // of the mixture is ever switched off
const uint GUIDING_MAX_SAMPLES = 25u;  // the whole 5x5 window

struct GuidingState {
  vec4 moments;  // E[X], E[Y], E[X^2], E[Y^2]
  vec4 extra;    // E[XY], pi, k (epochs trained), unused
};

GuidingState guidingInitialState() {
  // A wide lobe over the centre; unused until trained (k = 0 samples the BRDF only).
  return GuidingState(vec4(0.5, 0.5, 0.25 + 1.0 / 12.0, 0.25 + 1.0 / 12.0),
                      vec4(0.25, GUIDING_INITIAL_WEIGHT, 0.0, 0.0));
}

GuidingLobe lobeOf(GuidingState s) { return lobeFromMoments(s.moments, s.extra.x, s.extra.y); }

bool guidingStateFinite(GuidingState s) {
  return isFiniteVec(s.moments.xyz) && isFiniteFloat(s.moments.w) && isFiniteVec(s.extra.xyz) &&
         isFiniteFloat(s.extra.w);
}

// The paper's adaptive sample count N = (1 - min(k / kMax, 1)) * 15 + 5.
uint guidingSampleCount(float k, float kMax) {
  return uint((1.0 - min(k / kMax, 1.0)) * 15.0 + 5.0);
}

// One EM step over `count` samples at square points x[i] with weights w[i] and the BRDF's
// solid-angle density brdfPdf[i] there, blended into the history with alpha = 0.7^k (the
// paper's equation 4, read as the weight of the new estimate: a new history, k = 0, is the
// new estimate, an old one moves slowly). `iterations` > 1 repeats the E and M steps on the
// batch before blending (1 is the paper's single step). Samples with non-finite or
// non-positive weights are ignored; weights are scaled by their maximum, so 1e-30 and 1e30
// train alike; a batch with no usable weight leaves the state unchanged.
// A training sample both rules can use: a finite positive weight at a point of the square
// with a finite BRDF density.
bool guidingSampleUsable(vec2 x, float w, float brdfPdf) {
  return isFiniteFloat(w) && w > 0.0 && all(greaterThanEqual(x, vec2(0.0))) &&
         all(lessThanEqual(x, vec2(1.0))) && isFiniteFloat(brdfPdf);
}

GuidingState guidingEmStep(GuidingState state, vec2 x[GUIDING_MAX_SAMPLES],
                           float w[GUIDING_MAX_SAMPLES], float brdfPdfs[GUIDING_MAX_SAMPLES],
                           uint count, float kMax, uint iterations) {
  count = min(count, GUIDING_MAX_SAMPLES);
  float maxWeight = 0.0;
  for (uint i = 0u; i < count; ++i) {
    w[i] = guidingSampleUsable(x[i], w[i], brdfPdfs[i]) ? w[i] : 0.0;
    maxWeight = max(maxWeight, w[i]);
  }
  if (!(maxWeight > 0.0)) return state;
  // A history that never trained has no lobe yet: its first step is the weighted moments
  // with every sample assigned to the Gaussian, and pi stays at its initial value.
  bool untrained = state.extra.z < 0.5;
  GuidingState next = state;
  for (uint iteration = 0u; iteration < max(iterations, 1u); ++iteration) {
    GuidingLobe lobe = lobeOf(next);
    float pi = clamp(next.extra.y, GUIDING_MIN_WEIGHT, GUIDING_MAX_WEIGHT);
    float total = 0.0, gaussian = 0.0;
    vec4 moments = vec4(0.0);
    float momentXY = 0.0;
    for (uint i = 0u; i < count; ++i) {
      if (w[i] == 0.0) continue;
      float weight = w[i] / maxWeight;
      // E-step: the posterior that the Gaussian (not the BRDF) explains this sample, both
      // densities per unit solid angle.
      float g = pi * gaussianSquarePdf(lobe, x[i]) * INV_TWO_PI;
      float b = (1.0 - pi) * max(brdfPdfs[i], 0.0);
      float posterior = untrained ? 1.0 : (g + b > 0.0 ? g / (g + b) : 0.5);
      total += weight;
      gaussian += weight * posterior;
      float wp = weight * posterior;
      moments += wp * vec4(x[i], x[i] * x[i]);
      momentXY += wp * x[i].x * x[i].y;
    }
    if (gaussian > 0.0) {
      next.moments = moments / gaussian;
      next.extra = vec4(momentXY / gaussian, untrained ? pi : gaussian / total, 0.0, 0.0);
    } else {
      // The lobe explains none of the samples: EM's pi goes to 0 and the moments have no new
      // estimate, so they keep theirs. Without this a too-narrow lobe could never recover.
      next.extra.y = 0.0;
      break;
    }
    if (untrained) break;
  }
  float k = state.extra.z;
  float alpha = pow(0.7, k);
  GuidingState blended;
  blended.moments = mix(state.moments, next.moments, alpha);
  blended.extra.x = mix(state.extra.x, next.extra.x, alpha);
  blended.extra.y =
      clamp(mix(state.extra.y, next.extra.y, alpha), GUIDING_MIN_WEIGHT, GUIDING_MAX_WEIGHT);
  blended.extra.z = min(k + 1.0, kMax);
  blended.extra.w = 0.0;
  return guidingStateFinite(blended) ? blended : state;
}

// ---- Stepwise online EM with variance-aware choices (beyond the paper) ----------------------
// The paper blends normalised batch moments by 0.7^k with k capped: every batch moves the lobe
// alike, however little light it found, and after kMax frames the step stays at 0.028. Here
// Γ is read as averaged sufficient statistics (Cappé & Moulines 2009; Vorba et al. 2014):
//   s_W = extra.w (the mean training weight, an estimate of the pixel's integral),
//   s_G = pi s_W (the Gaussian's share), s_M = moments s_G (its moments),
// and each frame's batch b moves them by a step eta_k = (k + 1)^-exponent (mini-batch
// stepwise EM: 1 for a new history, never frozen, sum diverging). A dark batch moves the
// moments little because its b_G is small. Options, each a switch for the ablations:
// - a MAP prior (Vorba 2014): each batch's covariance gets `priorStrength` pseudo-weight of an
//   isotropic lobe of variance `priorVariance`, pi is pulled toward the paper's 0.05 by the
//   same strength, so a few samples on a line cannot collapse the lobe;
// - fitVariance: the M-step weighs each sample by its estimator value f / p under the
//   current mixture as well (the chi-square EM step: minimising E[f^2 / p^2] instead of
//   maximising likelihood), so the lobe spreads over what it undersamples;
// - varianceWeight: pi from a damped Newton step on the batch's estimate of the second moment
//   E[f^2 / p^2] (convex in pi), instead of the EM share;
// - outlierClamp: a trained pixel's training weights are capped at this many times its mean
//   (capped) weight, so one huge sample cannot throw the lobe, while weights that keep coming
//   raise the mean and so the cap within a few frames (training only: the estimate is
//   unbiased whatever the density);
// - maxWeight: the largest total pi. The BRDF's share 1 - pi bounds what the lobes may cost
//   where they miss (f^2 / p is at most 1 / (1 - pi) times the BRDF's there), and a batch of
//   25 rarely holds the rare paths the lobes miss, so its second moment underestimates them
//   and pi drifts up with training (docs/results/guiding-pi-cap.md);
// - maxEpochs: a floor on the step, eta >= (maxEpochs + 1)^-exponent, so a history that keeps
//   getting samples forgets at a fixed rate and follows lighting that changes (constant-step
//   stochastic approximation), at the cost of more noise in a static fit;
// - lightingTest: a lighting-change test (beyond depth and normal rejection): when the batch
//   estimates that sampling the mixture has more than (1 + lightingTest) times the second
//   moment of sampling the BRDF alone (guidingLightingChanged), the lobes restart from this
//   batch. The ratio is at most 1 / (1 - π), so lobes with π below lightingTest /
//   (1 + lightingTest) are never restarted: they cost little, and a young lobe is not judged
//   on one batch. No minimum effective sample size: a moved light shows in a batch as one or
//   two bright samples outside the lobes, and a floor of 3 (tried) kept the test from firing.
struct GuidingTraining {
  float stepExponent;   // eta_k = (k + 1)^-stepExponent
  float priorStrength;  // 0: no prior
  float priorVariance;  // the prior lobe's variance per axis (square units)
  bool fitVariance;
  bool varianceWeight;
  float outlierClamp;  // 0: off
  float lightingTest;  // 0: off; else restart above (1 + this) x the BRDF's second moment
  float maxWeight;     // the largest total pi (at most GUIDING_MAX_WEIGHT)
  float maxEpochs;     // k stops counting here, so eta stays at least (maxEpochs + 1)^-exponent
                       // (0: at GUIDING_MAX_EPOCHS)
  float batchSamples;  // > 0: the samples the batch stands for, of which it holds only some
                       // of those with light (WorldGuide); 0: the batch's own training samples
};

// The rule's push constants, named as addStepwiseTrainingParams (guiding_training.h) names the
// parameters that fill them: a pass that trains declares them with GUIDING_TRAINING_CONSTANTS
// in its push-constant block and reads them with guidingTrainingOf, so each new option is
// written once.
#define GUIDING_TRAINING_CONSTANTS                                                        \
  float stepExponent;                                                                     \
  float priorStrength;                                                                    \
  float priorVariance;                                                                    \
  uint fitVariance;                                                                       \
  uint varianceWeight;                                                                    \
  float outlierClamp;                                                                     \
  float lightingTest;                                                                     \
  float maxWeight;                                                                        \
  float maxEpochs;
#define guidingTrainingOf(c, batchSamples)                                                \
  GuidingTraining((c).stepExponent, (c).priorStrength, (c).priorVariance,                 \
                  (c).fitVariance != 0u, (c).varianceWeight != 0u, (c).outlierClamp,      \
                  (c).lightingTest, (c).maxWeight, (c).maxEpochs, (batchSamples))

// GuidingTraining.batchSamples for a batch of `batched` samples drawn from the `lit` of the
// `arrived` samples that carry light (MixtureTrain's wider windows, WorldGuide's cells): the
// batch's share of the lit ones, scaled to all that arrived; an all-dark batch (one dark
// sample, `lit` 0) stands for every sample that arrived.
float guidingBatchSamples(uint batched, uint lit, uint arrived) {
  return lit > 0u ? float(batched) * float(arrived) / float(lit) : float(arrived);
}

const float GUIDING_MAX_EPOCHS = 65536.0;  // k saturates here (eta is then ~4e-4)
const float GUIDING_MIN_POSTERIOR = 0.02;

// Second-moment derivatives of a one-sample mixture pi g + (1 - pi) b, for the samples of a
// batch with estimator values f_i / q_i = w_i (scaled by `scale`) and source density q_i:
// M(pi) = sum w_i^2 q_i / p_i. Returns (M', M'') at pi.
vec2 guidingSecondMomentSlope(float pi, float g[GUIDING_MAX_SAMPLES],
                              float b[GUIDING_MAX_SAMPLES], float w[GUIDING_MAX_SAMPLES],
                              float q[GUIDING_MAX_SAMPLES], uint count) {
  vec2 slope = vec2(0.0);
  for (uint i = 0u; i < count; ++i) {
    if (w[i] == 0.0) continue;
    float p = pi * g[i] + (1.0 - pi) * b[i];
    if (!(p > 0.0)) continue;
    float d = g[i] - b[i];
    float c = w[i] * w[i] * q[i] / (p * p);
    slope += vec2(-c * d, 2.0 * c * d * d / p);
  }
  return slope;
}

// The lighting test of GuidingTraining.lightingTest on a batch (weights w, already cleaned,
// and their largest, scale > 0; sourcePdfs, the densities the samples were drawn with). The
// batch's estimate of the second moment E[f^2 / p^2] of one-sample estimates drawn from the
// mixture, sum w^2 q / p_mix, against drawing from the BRDF alone, sum w^2 q / p_brdf: a
// history whose lobes the light has left costs up to 1 / (1 - pi) times the BRDF's variance,
// one that still fits costs less. The ratio asks whether the lobes help, not merely whether
// they are likely: a likelihood ratio is carried by the few samples still inside a lobe,
// which a moved light leaves where they were.
bool guidingLightingChanged(GuidingState lobes[GUIDING_LOBES], vec2 x[GUIDING_MAX_SAMPLES],
                            float w[GUIDING_MAX_SAMPLES], float brdfPdfs[GUIDING_MAX_SAMPLES],
                            float sourcePdfs[GUIDING_MAX_SAMPLES], uint count, float scale,
                            float threshold) {
  float piTotal = 0.0;
  GuidingLobe fit[GUIDING_LOBES];
  for (uint j = 0u; j < GUIDING_LOBES; ++j) {
    fit[j] = lobeOf(lobes[j]);
    piTotal += max(lobes[j].extra.y, 0.0);
  }
  piTotal = min(piTotal, GUIDING_MAX_WEIGHT);
  float mixtureMoment = 0.0, brdfMoment = 0.0;
  for (uint i = 0u; i < count; ++i) {
    float q = sourcePdfs[i];
    if (w[i] == 0.0 || !(q > 0.0) || !isFiniteFloat(q)) continue;
    float b = max(brdfPdfs[i], 0.0);
    if (!(b > 0.0)) return false;  // only the lobes reach it: they are not what failed
    float ws = w[i] / scale;
    float g = 0.0;
    for (uint j = 0u; j < GUIDING_LOBES; ++j)
      g += max(lobes[j].extra.y, 0.0) * gaussianSquarePdf(fit[j], x[i]) * INV_TWO_PI;
    float mixture = g + (1.0 - piTotal) * b;
    mixtureMoment += ws * ws * (q / mixture);
    brdfMoment += ws * ws * (q / b);
  }
  return brdfMoment > 0.0 && mixtureMoment > (1.0 + threshold) * brdfMoment;
}

// k (epochs trained), kept in every lobe's layer alike; lobe 0's is read.
float guidingEpochs(GuidingState lobes[GUIDING_LOBES]) { return lobes[0].extra.z; }

// Seeds K lobes from a first batch (k = 0) with no BRDF competitor: the heaviest sample seeds
// lobe 0, then each next lobe the sample farthest (weighted) from the seeds so far (a
// deterministic k-means++); a few EM iterations among the lobes follow. A lobe no sample
// reaches keeps its seed.
void guidingSeedLobes(inout GuidingState lobes[GUIDING_LOBES], vec2 x[GUIDING_MAX_SAMPLES],
                      float ws[GUIDING_MAX_SAMPLES], uint count) {
  vec2 seeds[GUIDING_LOBES];
  for (uint j = 0u; j < GUIDING_LOBES; ++j) {
    float best = -1.0;
    seeds[j] = vec2(0.5);
    for (uint i = 0u; i < count; ++i) {
      if (ws[i] == 0.0) continue;
      float d = 1.0;
      for (uint l = 0u; l < j; ++l) d = min(d, dot(x[i] - seeds[l], x[i] - seeds[l]));
      if (ws[i] * d > best) {
        best = ws[i] * d;
        seeds[j] = x[i];
      }
    }
  }
  const float seedVariance = 0.01;
  for (uint j = 0u; j < GUIDING_LOBES; ++j) {
    lobes[j].moments = vec4(seeds[j], seeds[j] * seeds[j] + seedVariance);
    lobes[j].extra.x = seeds[j].x * seeds[j].y;
  }
  for (int iteration = 0; iteration < (GUIDING_LOBES > 1 ? 4 : 1); ++iteration) {
    GuidingLobe fit[GUIDING_LOBES];
    for (uint j = 0u; j < GUIDING_LOBES; ++j) fit[j] = lobeOf(lobes[j]);
    vec4 moments[GUIDING_LOBES];
    float xy[GUIDING_LOBES], weight[GUIDING_LOBES];
    for (uint j = 0u; j < GUIDING_LOBES; ++j) {
      moments[j] = vec4(0.0);
      xy[j] = 0.0;
      weight[j] = 0.0;
    }
    for (uint i = 0u; i < count; ++i) {
      if (ws[i] == 0.0) continue;
      float g[GUIDING_LOBES];
      float sum = 0.0;
      for (uint j = 0u; j < GUIDING_LOBES; ++j) {
        g[j] = GUIDING_LOBES > 1 ? gaussianSquarePdf(fit[j], x[i]) : 1.0;
        sum += g[j];
      }
      for (uint j = 0u; j < GUIDING_LOBES; ++j) {
        float r = sum > 0.0 ? g[j] / sum : 1.0 / float(GUIDING_LOBES);
        moments[j] += ws[i] * r * vec4(x[i], x[i] * x[i]);
        xy[j] += ws[i] * r * x[i].x * x[i].y;
        weight[j] += ws[i] * r;
      }
    }
    for (uint j = 0u; j < GUIDING_LOBES; ++j) {
      if (!(weight[j] > 0.0)) continue;  // an empty lobe keeps its seed
      lobes[j].moments = moments[j] / weight[j];
      lobes[j].extra.x = xy[j] / weight[j];
    }
  }
}

// One stepwise EM step of K lobes + BRDF (K = GUIDING_LOBES; K = 1 is the single-lobe rule).
// Each lobe has its own statistics s_Gj = pi_j s_W and moments; the E-step splits each sample
// among the lobes and the BRDF by their densities (each lobe's posterior floored, so no lobe
// starves). The lobes are never blended with other pixels' lobes (Reproject moves a texel's
// set whole; neighbours share samples, not lobes), so their order only matters within a pixel.
void guidingMixtureStep(inout GuidingState lobes[GUIDING_LOBES], vec2 x[GUIDING_MAX_SAMPLES],
                        float w[GUIDING_MAX_SAMPLES], float brdfPdfs[GUIDING_MAX_SAMPLES],
                        float sourcePdfs[GUIDING_MAX_SAMPLES], uint count, GuidingTraining t) {
  count = min(count, GUIDING_MAX_SAMPLES);
  float k = guidingEpochs(lobes);
  bool untrained = k < 0.5;
  float historyWeight = untrained ? 0.0 : max(lobes[0].extra.w, 0.0);
  float cap = (t.outlierClamp > 0.0 && historyWeight > 0.0) ? t.outlierClamp * historyWeight
                                                              : uintBitsToFloat(0x7f7fffffu);
  // A sample with sourcePdfs < 0 is not in the training set (a guided sample, a failed one);
  // every other one counts toward the mean weight s_W, a black one as a measured zero.
  // Weights are scaled by their largest so sums of squares stay finite for any radiance; the
  // scale is undone where statistics are stored.
  float scale = 0.0, measured = 0.0;
  for (uint i = 0u; i < count; ++i) {
    measured += sourcePdfs[i] >= 0.0 ? 1.0 : 0.0;
    bool usable = guidingSampleUsable(x[i], w[i], brdfPdfs[i]) && brdfPdfs[i] >= 0.0 &&
                  isFiniteFloat(sourcePdfs[i]) && sourcePdfs[i] > 0.0;
    w[i] = usable ? w[i] : 0.0;
    scale = max(scale, w[i]);
  }
  if (t.batchSamples > 0.0 && measured > 0.0) measured = t.batchSamples;
  if (!(measured > 0.0)) return;
  float piMax = clamp(t.maxWeight, GUIDING_MIN_WEIGHT, GUIDING_MAX_WEIGHT);
  float kLimit =
      t.maxEpochs > 0.0 ? clamp(t.maxEpochs, 1.0, GUIDING_MAX_EPOCHS) : GUIDING_MAX_EPOCHS;
  k = min(k, kLimit);  // a history trained under a higher limit steps as this one says
  float eta = untrained ? 1.0 : pow(k + 1.0, -t.stepExponent);
  float nextK = untrained ? 0.0 : min(k + 1.0, kLimit);
  if (!untrained && t.lightingTest > 0.0 && scale > 0.0 &&
      guidingLightingChanged(lobes, x, w, brdfPdfs, sourcePdfs, count, scale, t.lightingTest)) {
    untrained = true;  // restart: this batch seeds the lobes, as for a new history
  }
  if (!(scale > 0.0)) {
    // Nothing but darkness: the mean weight decays; the lobes keep their shapes.
    for (uint j = 0u; j < GUIDING_LOBES; ++j) {
      lobes[j].extra.w = (1.0 - eta) * historyWeight;
      lobes[j].extra.z = nextK;
    }
    return;
  }
  GuidingState before[GUIDING_LOBES] = lobes;
  float historyMean = historyWeight / scale;  // the pixel's integral in batch units
  float ws[GUIDING_MAX_SAMPLES], b[GUIDING_MAX_SAMPLES];
  float total = 0.0;
  for (uint i = 0u; i < GUIDING_MAX_SAMPLES; ++i) {
    ws[i] = i < count && w[i] > 0.0 ? min(w[i], cap) / scale : 0.0;
    b[i] = i < count ? brdfPdfs[i] : 0.0;
    total += ws[i];
  }
  float batchW = total / measured;
  if (untrained) {
    // The first batch places the lobes; pi stays at its initial value, split evenly.
    guidingSeedLobes(lobes, x, ws, count);
    for (uint j = 0u; j < GUIDING_LOBES; ++j) {
      lobes[j].extra.y = GUIDING_INITIAL_WEIGHT / float(GUIDING_LOBES);
      lobes[j].extra.z = 1.0;
      lobes[j].extra.w = batchW * scale;
    }
    bool finite = true;
    for (uint j = 0u; j < GUIDING_LOBES; ++j) finite = finite && guidingStateFinite(lobes[j]);
    if (!finite) lobes = before;
    return;
  }
  GuidingLobe fit[GUIDING_LOBES];
  float pis[GUIDING_LOBES];
  float piTotal = 0.0;
  for (uint j = 0u; j < GUIDING_LOBES; ++j) {
    fit[j] = lobeOf(lobes[j]);
    pis[j] = max(lobes[j].extra.y, 0.0);
    piTotal += pis[j];
  }
  if (piTotal > piMax) {
    for (uint j = 0u; j < GUIDING_LOBES; ++j) pis[j] *= piMax / piTotal;
    piTotal = piMax;
  }
  // E-step and the batch's statistics per lobe (in batch units).
  vec4 moments[GUIDING_LOBES];
  float momentXY[GUIDING_LOBES], gaussian[GUIDING_LOBES], fitTotal[GUIDING_LOBES];
  for (uint j = 0u; j < GUIDING_LOBES; ++j) {
    moments[j] = vec4(0.0);
    momentXY[j] = 0.0;
    gaussian[j] = 0.0;
    fitTotal[j] = 0.0;
  }
  for (uint i = 0u; i < count; ++i) {
    if (ws[i] == 0.0) continue;
    float g[GUIDING_LOBES];
    float mixture = (1.0 - piTotal) * b[i];
    for (uint j = 0u; j < GUIDING_LOBES; ++j) {
      g[j] = gaussianSquarePdf(fit[j], x[i]) * INV_TWO_PI;
      mixture += pis[j] * g[j];
    }
    float fitScale = 1.0;
    if (t.fitVariance && historyMean > 0.0 && mixture > 0.0) {
      // f / p relative to the integral: 1 everywhere for a zero-variance density. Bounded so
      // a sample the mixture can hardly produce weighs at most 100x.
      fitScale = clamp(ws[i] * sourcePdfs[i] / (mixture * historyMean), 0.01, 100.0);
    }
    for (uint j = 0u; j < GUIDING_LOBES; ++j) {
      // The posterior has a floor, so a lobe stuck where no light arrives any more (it moved,
      // a reprojection was wrong) still feels the new samples and moves to them.
      float posterior = mixture > 0.0 ? pis[j] * g[j] / mixture : 0.5 / float(GUIDING_LOBES);
      posterior = max(posterior, GUIDING_MIN_POSTERIOR);
      gaussian[j] += ws[i] * posterior;
      float fitWeight = ws[i] * posterior * fitScale;
      fitTotal[j] += fitWeight;
      moments[j] += fitWeight * vec4(x[i], x[i] * x[i]);
      momentXY[j] += fitWeight * x[i].x * x[i].y;
    }
  }
  float newW = (1.0 - eta) * historyMean + eta * batchW;
  float newPis[GUIDING_LOBES];
  float newPiTotal = 0.0;
  for (uint j = 0u; j < GUIDING_LOBES; ++j) {
    float batchG = gaussian[j] / measured;
    if (fitTotal[j] > 0.0 && batchG > 0.0) {
      vec4 batchMoments = moments[j] / fitTotal[j];
      float batchXY = momentXY[j] / fitTotal[j];
      if (t.priorStrength > 0.0) {
        // Conjugate prior on the covariance: pseudo-weight `priorStrength` of a lobe with the
        // batch's own mean and variance priorVariance, so the mean is unbiased by the prior.
        vec2 mean = batchMoments.xy;
        vec4 prior = vec4(mean, mean * mean + t.priorVariance);
        batchMoments = (batchMoments + t.priorStrength * prior) / (1.0 + t.priorStrength);
        batchXY = (batchXY + t.priorStrength * mean.x * mean.y) / (1.0 + t.priorStrength);
      }
      float oldG = (1.0 - eta) * pis[j] * historyMean;
      float newG = oldG + eta * batchG;
      float share = newG > 0.0 ? eta * batchG / newG : 1.0;
      lobes[j].moments = mix(lobes[j].moments, batchMoments, share);
      lobes[j].extra.x = mix(lobes[j].extra.x, batchXY, share);
    }
    // The prior on pi acts on each batch's share, so it weighs the same whatever eta is.
    float priorShare = GUIDING_INITIAL_WEIGHT / float(GUIDING_LOBES) * batchW;
    float batchGPrior = (batchG + t.priorStrength * priorShare) / (1.0 + t.priorStrength);
    newPis[j] =
        newW > 0.0 ? ((1.0 - eta) * pis[j] * historyMean + eta * batchGPrior) / newW : pis[j];
    newPiTotal += newPis[j];
  }
  if (t.varianceWeight) {
    // One Newton step on the batch's second moment in the guide's total weight, the lobes'
    // relative weights as EM gave them, bounded and blended by eta like every other
    // statistic: a stochastic approximation of the minimiser. (Solving each small batch to its
    // own minimum instead is biased: the clamped minima of noisy batches skew toward the
    // bounds.) M'' >= 0 (convex), so a flat batch leaves pi alone.
    float g[GUIDING_MAX_SAMPLES];
    for (uint j = 0u; j < GUIDING_LOBES; ++j) fit[j] = lobeOf(lobes[j]);
    for (uint i = 0u; i < GUIDING_MAX_SAMPLES; ++i) {
      g[i] = 0.0;
      if (i >= count || ws[i] == 0.0 || !(newPiTotal > 0.0)) continue;
      for (uint j = 0u; j < GUIDING_LOBES; ++j)
        g[i] += newPis[j] / newPiTotal * gaussianSquarePdf(fit[j], x[i]) * INV_TWO_PI;
    }
    float target = piTotal;
    vec2 slope = guidingSecondMomentSlope(piTotal, g, b, ws, sourcePdfs, count);
    if (slope.y > 0.0) target = piTotal - clamp(slope.x / slope.y, -0.25, 0.25);
    target = clamp(target, GUIDING_MIN_WEIGHT, piMax);
    target = (target + t.priorStrength * GUIDING_INITIAL_WEIGHT) / (1.0 + t.priorStrength);
    float chosen = mix(piTotal, target, eta);
    for (uint j = 0u; j < GUIDING_LOBES; ++j)
      newPis[j] = newPiTotal > 0.0 ? newPis[j] * chosen / newPiTotal : chosen / float(GUIDING_LOBES);
    newPiTotal = chosen;
  }
  // pi in total within [GUIDING_MIN_WEIGHT, piMax], as for one lobe.
  float bounded = clamp(newPiTotal, GUIDING_MIN_WEIGHT, piMax);
  bool finite = true;
  for (uint j = 0u; j < GUIDING_LOBES; ++j) {
    float pi = newPiTotal > 0.0 ? newPis[j] * bounded / newPiTotal : bounded / float(GUIDING_LOBES);
    lobes[j].extra.y = pi;
    lobes[j].extra.z = nextK;
    lobes[j].extra.w = newW * scale;
    finite = finite && guidingStateFinite(lobes[j]) && lobes[j].extra.w >= 0.0;
  }
  if (!finite) lobes = before;
}

#if GUIDING_LOBES == 1
// The single-lobe form of guidingMixtureStep (the pixel's whole Γ is one GuidingState).
GuidingState guidingStepwiseStep(GuidingState state, vec2 x[GUIDING_MAX_SAMPLES],
                                 float w[GUIDING_MAX_SAMPLES], float brdfPdfs[GUIDING_MAX_SAMPLES],
                                 float sourcePdfs[GUIDING_MAX_SAMPLES], uint count,
                                 GuidingTraining t) {
  GuidingState lobes[1] = GuidingState[1](state);
  guidingMixtureStep(lobes, x, w, brdfPdfs, sourcePdfs, count, t);
  return lobes[0];
}
#endif

// ---- Moving Γ between hemisphere frames (Reproject) -----------------------------------------
// The frame of a normal is deterministic (orthonormalBasis), so a state is tied to the normal
// it was learned under. Under another normal the same world directions land elsewhere in the
// square: the mean moves with the directions and the covariance with the map's Jacobian,
// Σ' = J Σ Jᵀ, so a lobe aimed at a fixed world direction stays aimed at it.

// A square point of one frame (t, b, n) as a square point of another; false when the direction
// lies below the other hemisphere.
bool squareToOtherFrame(vec2 x, mat3 fromFrame, mat3 toFrame, out vec2 y) {
  vec3 world = fromFrame * squareToHemisphereEqualArea(x);
  vec3 local = transpose(toFrame) * world;
  y = hemisphereToSquareEqualArea(local);
  return local.z > 0.0;
}

mat3 hemisphereFrame(vec3 n) {
  vec3 t, b;
  orthonormalBasis(n, t, b);
  return mat3(t, b, n);
}

// The covariance the moments describe, before any regularisation (xx, xy, yy).
vec3 momentCovariance(GuidingState s) {
  vec2 mean = s.moments.xy;
  return vec3(max(s.moments.z - mean.x * mean.x, 0.0), s.extra.x - mean.x * mean.y,
              max(s.moments.w - mean.y * mean.y, 0.0));
}

GuidingState stateFromLobe(vec2 mean, vec3 covariance, vec4 extra) {
  GuidingState s;
  s.moments = vec4(mean, covariance.x + mean.x * mean.x, covariance.z + mean.y * mean.y);
  s.extra = vec4(covariance.y + mean.x * mean.y, extra.yzw);
  return s;
}

// Re-expresses a state learned under `oldNormal` in the frame of `newNormal`. The mean is
// mapped exactly (its world direction is kept); the covariance by the unscented transform:
// the four sigma points mu ± sqrt(2) L e_i (L the Cholesky factor) mapped into the new square,
// their spread around the new mean. A Jacobian at the mean would be exact for small lobes but
// the concentric map has kinks on the square's diagonals, and sigma points a lobe's size
// apart average over them. Returns false (and the state unchanged) when the mean points below
// the new hemisphere or the result is not finite; the caller then starts a new history.
bool guidingChangeFrame(inout GuidingState s, mat3 fromFrame, mat3 toFrame) {
  vec2 mean = clamp(s.moments.xy, 0.0, 1.0);
  vec2 newMean;
  if (!squareToOtherFrame(mean, fromFrame, toFrame, newMean)) return false;
  vec3 c = momentCovariance(s);
  float l11 = sqrt(c.x);
  float l21 = l11 > 0.0 ? c.y / l11 : 0.0;
  float l22 = sqrt(max(c.z - l21 * l21, 0.0));
  vec2 axes[2] = vec2[2](SQRT_TWO * vec2(l11, l21), SQRT_TWO * vec2(0.0, l22));
  vec3 moved = vec3(0.0);  // xx, xy, yy
  for (int i = 0; i < 4; ++i) {
    vec2 point = clamp(mean + ((i & 1) == 0 ? 1.0 : -1.0) * axes[i >> 1], 0.0, 1.0);
    vec2 mapped;
    // A sigma point below the new horizon adds no spread (the part of the lobe that remains
    // above it is what matters).
    if (!squareToOtherFrame(point, fromFrame, toFrame, mapped)) continue;
    vec2 d = mapped - newMean;
    moved += 0.25 * vec3(d.x * d.x, d.x * d.y, d.y * d.y);
  }
  // A unit-square lobe never needs more spread than a uniform one (variance 1/12) has.
  float xx = min(moved.x, 0.25), yy = min(moved.z, 0.25);
  float limit = sqrt(xx * yy);
  vec3 newCovariance = vec3(xx, clamp(moved.y, -limit, limit), yy);
  GuidingState next = stateFromLobe(newMean, newCovariance, s.extra);
  if (!guidingStateFinite(next)) return false;
  s = next;
  return true;
}

bool guidingChangeFrame(inout GuidingState s, vec3 oldNormal, vec3 newNormal) {
  return guidingChangeFrame(s, hemisphereFrame(oldNormal), hemisphereFrame(newNormal));
}

// ---- Training samples from VPLs (MixtureTrain) ---------------------------------------------
// The solid-angle density at x of the direction toward y, for a direction that was generated
// at `source` with solid-angle density `sourcePdf`: the density per unit area at y is
// sourcePdf |cos θ'| / d'², and back to solid angle at x it gains d² / |cos θ| (θ, θ' the
// angles at y to x and to the source). Returns 0 where the conversion is undefined.
float retargetedPdf(float sourcePdf, vec3 source, vec3 x, vec3 y, vec3 yNormal) {
  vec3 toSource = source - y, toX = x - y;
  float d2Source = dot(toSource, toSource), d2X = dot(toX, toX);
  if (!(d2Source > 0.0) || !(d2X > 0.0)) return 0.0;
  float cosSource = abs(dot(yNormal, toSource)) * inversesqrt(d2Source);
  float cosX = abs(dot(yNormal, toX)) * inversesqrt(d2X);
  if (!(cosX > 1e-4)) return 0.0;
  float pdf = sourcePdf * (cosSource / d2Source) * (d2X / cosX);
  return isFiniteFloat(pdf) ? pdf : 0.0;
}

#endif
