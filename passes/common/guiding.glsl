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

// The mixture density used everywhere a guided sample's pdf is needed (MIS included).
float guidedMixturePdf(GuidingLobe lobe, BrdfParams m, vec3 wo, vec3 wi) {
  return lobe.weight * guidingLobePdf(lobe, wi) + (1.0 - lobe.weight) * brdfPdf(m, wo, wi);
}

// One sample of the mixture: u.z picks the component. Returns false for a null sample.
// `guided` tells which component produced it.
bool sampleGuidedMixture(GuidingLobe lobe, BrdfParams m, vec3 wo, vec3 u, out vec3 wi,
                         out float pdf, out bool guided) {
  guided = u.z < lobe.weight;
  pdf = 0.0;
  if (guided) {
    if (!sampleGuidingLobe(lobe, u.xy, wi)) return false;
  } else {
    // Reuse u.z's remainder for the BRDF's own lobe choice.
    float uz = (u.z - lobe.weight) / max(1.0 - lobe.weight, 1e-7);
    float brdfPdfValue;
    vec3 weight;
    if (!brdfSample(m, wo, vec3(u.xy, clamp(uz, 0.0, 0.99999994)), wi, brdfPdfValue, weight)) {
      return false;
    }
  }
  pdf = guidedMixturePdf(lobe, m, wo, wi);
  return pdf > 0.0;
}

// ---- Online EM (Vorba et al. 2014, one lobe) -----------------------------------------------
// Γ per pixel, two vec4: (E[X], E[Y], E[X^2], E[Y^2]) and (E[XY], pi, k, unused), the moments
// weighted by the luminance of Li fr cos over the density the direction was generated with.
const float GUIDING_INITIAL_WEIGHT = 0.05;  // a new history's pi (the paper)
const float GUIDING_MIN_WEIGHT = 0.02;      // pi stays within these, so neither component
const float GUIDING_MAX_WEIGHT = 0.95;      // of the mixture is ever switched off
const uint GUIDING_MAX_SAMPLES = 20u;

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
GuidingState guidingEmStep(GuidingState state, vec2 x[GUIDING_MAX_SAMPLES],
                           float w[GUIDING_MAX_SAMPLES], float brdfPdfs[GUIDING_MAX_SAMPLES],
                           uint count, float kMax, uint iterations) {
  count = min(count, GUIDING_MAX_SAMPLES);
  float maxWeight = 0.0;
  for (uint i = 0u; i < count; ++i) {
    bool usable = isFiniteFloat(w[i]) && w[i] > 0.0 && all(greaterThanEqual(x[i], vec2(0.0))) &&
                  all(lessThanEqual(x[i], vec2(1.0))) && isFiniteFloat(brdfPdfs[i]);
    w[i] = usable ? w[i] : 0.0;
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
//   unbiased whatever the density).
struct GuidingTraining {
  float kMax;           // epochs after which N stops changing
  float stepExponent;   // eta_k = (k + 1)^-stepExponent
  float priorStrength;  // 0: no prior
  float priorVariance;  // the prior lobe's variance per axis (square units)
  bool fitVariance;
  bool varianceWeight;
  float outlierClamp;  // 0: off
};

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

GuidingState guidingStepwiseStep(GuidingState state, vec2 x[GUIDING_MAX_SAMPLES],
                                 float w[GUIDING_MAX_SAMPLES], float brdfPdfs[GUIDING_MAX_SAMPLES],
                                 float sourcePdfs[GUIDING_MAX_SAMPLES], uint count,
                                 GuidingTraining t) {
  count = min(count, GUIDING_MAX_SAMPLES);
  bool untrained = state.extra.z < 0.5;
  float historyWeight = untrained ? 0.0 : max(state.extra.w, 0.0);
  float cap = (t.outlierClamp > 0.0 && historyWeight > 0.0) ? t.outlierClamp * historyWeight
                                                              : uintBitsToFloat(0x7f7fffffu);
  // Weights are scaled by their largest so sums of squares stay finite for any radiance; the
  // scale is undone where statistics are stored.
  // A sample with sourcePdfs < 0 is not in the training set (a guided sample, a failed one);
  // every other one counts toward the mean weight s_W, a black one as a measured zero.
  float scale = 0.0, measured = 0.0;
  for (uint i = 0u; i < count; ++i) {
    measured += sourcePdfs[i] >= 0.0 ? 1.0 : 0.0;
    bool usable = isFiniteFloat(w[i]) && w[i] > 0.0 && all(greaterThanEqual(x[i], vec2(0.0))) &&
                  all(lessThanEqual(x[i], vec2(1.0))) && isFiniteFloat(brdfPdfs[i]) &&
                  brdfPdfs[i] >= 0.0 && isFiniteFloat(sourcePdfs[i]) && sourcePdfs[i] > 0.0;
    w[i] = usable ? w[i] : 0.0;
    scale = max(scale, w[i]);
  }
  if (!(measured > 0.0)) return state;
  float eta = untrained ? 1.0 : pow(state.extra.z + 1.0, -t.stepExponent);
  if (!(scale > 0.0)) {
    // Nothing but darkness: the mean weight decays; the lobe keeps its shape.
    GuidingState next = state;
    next.extra.w = (1.0 - eta) * historyWeight;
    next.extra.z = untrained ? 0.0 : min(state.extra.z + 1.0, GUIDING_MAX_EPOCHS);
    return next;
  }
  GuidingLobe lobe = lobeOf(state);
  float pi = clamp(state.extra.y, GUIDING_MIN_WEIGHT, GUIDING_MAX_WEIGHT);
  float g[GUIDING_MAX_SAMPLES], b[GUIDING_MAX_SAMPLES], ws[GUIDING_MAX_SAMPLES];
  float historyMean = historyWeight / scale;  // the pixel's integral in batch units
  float total = 0.0, gaussian = 0.0, fitTotal = 0.0;
  vec4 moments = vec4(0.0);
  float momentXY = 0.0;
  for (uint i = 0u; i < GUIDING_MAX_SAMPLES; ++i) {
    g[i] = 0.0;
    b[i] = 0.0;
    ws[i] = 0.0;
    if (i >= count || w[i] == 0.0) continue;
    ws[i] = min(w[i], cap) / scale;
    total += ws[i];
    g[i] = gaussianSquarePdf(lobe, x[i]) * INV_TWO_PI;
    b[i] = brdfPdfs[i];
    float mixture = pi * g[i] + (1.0 - pi) * b[i];
    // The posterior has a floor, so a lobe stuck where no light arrives any more (it moved, a
    // reprojection was wrong) still feels the new samples and moves to them.
    float posterior = untrained ? 1.0 : (mixture > 0.0 ? pi * g[i] / mixture : 0.5);
    posterior = max(posterior, GUIDING_MIN_POSTERIOR);
    gaussian += ws[i] * posterior;
    float fitWeight = ws[i] * posterior;
    if (t.fitVariance && !untrained && historyMean > 0.0 && mixture > 0.0) {
      // f / p relative to the integral: 1 everywhere for a zero-variance density. Bounded so
      // a sample the mixture can hardly produce weighs at most 100x.
      fitWeight *= clamp(ws[i] * sourcePdfs[i] / (mixture * historyMean), 0.01, 100.0);
    }
    fitTotal += fitWeight;
    moments += fitWeight * vec4(x[i], x[i] * x[i]);
    momentXY += fitWeight * x[i].x * x[i].y;
  }
  // The batch's averaged statistics (in batch units): b_W, b_G and the Gaussian's moments.
  float batchW = total / measured, batchG = gaussian / measured;
  // The prior on pi acts on each batch's share, so it weighs the same whatever eta is.
  float priorShare = GUIDING_INITIAL_WEIGHT * batchW;
  float batchGPrior = (batchG + t.priorStrength * priorShare) / (1.0 + t.priorStrength);
  GuidingState next = state;
  if (fitTotal > 0.0 && batchG > 0.0) {
    vec4 batchMoments = moments / fitTotal;
    float batchXY = momentXY / fitTotal;
    if (t.priorStrength > 0.0) {
      // Conjugate prior on the covariance: pseudo-weight `priorStrength` of a lobe with the
      // batch's own mean and variance priorVariance, so the mean is unbiased by the prior.
      vec2 mean = batchMoments.xy;
      vec4 prior = vec4(mean, mean * mean + t.priorVariance);
      batchMoments = (batchMoments + t.priorStrength * prior) / (1.0 + t.priorStrength);
      batchXY = (batchXY + t.priorStrength * mean.x * mean.y) / (1.0 + t.priorStrength);
    }
    float oldG = untrained ? 0.0 : (1.0 - eta) * pi * historyMean;
    float newG = oldG + eta * batchG;
    float share = newG > 0.0 ? eta * batchG / newG : 1.0;
    next.moments = mix(state.moments, batchMoments, share);
    next.extra.x = mix(state.extra.x, batchXY, share);
  }
  float newW = (1.0 - eta) * (untrained ? 0.0 : historyMean) + eta * batchW;
  float newPi;
  if (untrained) {
    newPi = state.extra.y;  // the first batch fits the lobe; pi stays at its initial value
  } else if (t.varianceWeight) {
    // One Newton step on the batch's second moment, with the new lobe, bounded and blended
    // by eta like every other statistic: a stochastic approximation of the minimiser. (Solving
    // each small batch to its own minimum instead is biased: the clamped minima of noisy
    // batches skew toward the bounds.) M'' >= 0 (convex), so a flat batch leaves pi alone.
    GuidingLobe fitted = lobeOf(next);
    for (uint i = 0u; i < count; ++i)
      g[i] = ws[i] > 0.0 ? gaussianSquarePdf(fitted, x[i]) * INV_TWO_PI : 0.0;
    float target = pi;
    vec2 slope = guidingSecondMomentSlope(pi, g, b, ws, sourcePdfs, count);
    if (slope.y > 0.0) target = pi - clamp(slope.x / slope.y, -0.25, 0.25);
    target = clamp(target, GUIDING_MIN_WEIGHT, GUIDING_MAX_WEIGHT);
    target = (target + t.priorStrength * GUIDING_INITIAL_WEIGHT) / (1.0 + t.priorStrength);
    newPi = mix(pi, target, eta);
  } else {
    newPi = newW > 0.0 ? ((1.0 - eta) * pi * historyMean + eta * batchGPrior) / newW : pi;
  }
  next.extra.y = clamp(newPi, GUIDING_MIN_WEIGHT, GUIDING_MAX_WEIGHT);
  next.extra.z = min(state.extra.z + 1.0, GUIDING_MAX_EPOCHS);
  next.extra.w = newW * scale;
  if (!guidingStateFinite(next) || !(next.extra.w >= 0.0)) return state;
  return next;
}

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
bool guidingChangeFrame(inout GuidingState s, vec3 oldNormal, vec3 newNormal) {
  mat3 fromFrame = hemisphereFrame(oldNormal);
  mat3 toFrame = hemisphereFrame(newNormal);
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
