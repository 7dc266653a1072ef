#version 460
// Runs a training rule for many frames per thread. Mode 0: hostile inputs (NaN, Inf, huge and
// tiny weights, points outside and on the square's edges); mode 1: samples of a known
// Gaussian with a uniform BRDF, to check EM finds it; mode 2: mode 1 with one huge sample far
// from the Gaussian every 37th batch; mode 3: mode 1 for half the frames, then all-zero batches;
// mode 4: every sample on one point (a corner, an edge, then the centre); mode 5: a target
// that is as broad as the uniform BRDF; mode 6: mode 1 whose Gaussian jumps to (0.7, 0.3) at
// frame 100 (a moved light); mode 8: mode 1 with three samples in four dark (all but i = 0,
// 4, 8, ...); mode 7: as many lit samples as mode 8 has, alone in the batch, which stands for
// the n samples of mode 8 (batchSamples).
// Rule (pc.rule): 0 the paper's guidingEmStep; 1 stepwise EM; 2 stepwise with the MAP prior,
// the chi-square fit, pi by the second moment and the outlier clamp; 3 stepwise with the prior
// and the outlier clamp only; 4 rule 2 with the lighting-change test; 5 rule 2 with pi capped
// at 0.5 (maxWeight); 6 rule 2 with k stopping at 8 (maxEpochs).
#include "common/guiding.glsl"
#include "common/random.glsl"

layout(local_size_x = 64) in;
struct Result { vec4 moments; vec4 extra; vec4 flags; };  // flags: x = 1 if ever non-finite or out of range
layout(std430, binding = 0) writeonly buffer Results { Result r[]; } results;
layout(push_constant) uniform Constants { uint threads; uint frames; uint mode; uint rule; } pc;

GuidingTraining trainingOf(uint rule) {
  bool full = rule == 2u || rule >= 4u;  // pg.json's options
  GuidingTraining t;
  t.stepExponent = 0.7;
  t.priorStrength = rule >= 2u ? 0.1 : 0.0;
  t.priorVariance = 0.01;
  t.fitVariance = full;
  t.varianceWeight = full;
  t.outlierClamp = rule >= 2u ? 20.0 : 0.0;
  t.lightingTest = rule == 4u ? 0.5 : 0.0;
  t.maxWeight = rule == 5u ? 0.5 : GUIDING_MAX_WEIGHT;
  t.maxEpochs = rule == 6u ? 8.0 : 0.0;
  t.batchSamples = 0.0;
  return t;
}

void main() {
  uint id = gl_GlobalInvocationID.x;
  if (id >= pc.threads) return;
  Rng rng = rngInit(uvec2(id, 3u), 0u, 99u);
  GuidingState state = guidingInitialState();
  float bad = 0.0;
  const float nan = uintBitsToFloat(0x7fc00000u), inf = uintBitsToFloat(0x7f800000u);
  for (uint f = 0u; f < pc.frames; ++f) {
    vec2 x[GUIDING_MAX_SAMPLES];
    float w[GUIDING_MAX_SAMPLES];
    float p[GUIDING_MAX_SAMPLES];
    float q[GUIDING_MAX_SAMPLES];  // the density each sample was drawn with
    uint n = guidingSampleCount(min(state.extra.z, 10.0), 10.0);
    for (uint i = 0u; i < GUIDING_MAX_SAMPLES; ++i) {
      q[i] = INV_TWO_PI;
      if (pc.mode == 1u || pc.mode == 2u || pc.mode == 3u || pc.mode >= 6u) {
        vec2 centre = pc.mode == 6u && f >= 100u ? vec2(0.7, 0.3) : vec2(0.3, 0.6);
        // N((0.3, 0.6), diag(0.01, 0.004)) by Box-Muller, clamped into the square: a target
        // f = q, so every weight f / q is 1.
        float r = sqrt(-2.0 * log(max(1.0 - rngNext(rng), 1e-30))), a = TWO_PI * rngNext(rng);
        x[i] = clamp(centre + vec2(0.1, 0.063) * r * vec2(cos(a), sin(a)), 0.0, 1.0);
        w[i] = 1.0;
        p[i] = INV_TWO_PI;
        vec2 d = (x[i] - centre) / vec2(0.1, 0.063);
        q[i] = max(exp(-0.5 * dot(d, d)) / (TWO_PI * 0.1 * 0.063), 1e-6) * INV_TWO_PI;
        if (pc.mode == 2u && i == 0u && f % 37u == 36u) {
          x[i] = vec2(0.9, 0.1);
          w[i] = 1e6;
          q[i] = INV_TWO_PI;
        }
        if (pc.mode == 3u && f >= pc.frames / 2u) w[i] = 0.0;
        if (pc.mode == 8u && i % 4u != 0u) w[i] = 0.0;
        continue;
      }
      if (pc.mode == 4u) {
        uint phase = (3u * f) / max(pc.frames, 1u);
        x[i] = phase == 0u ? vec2(1.0, 1.0) : (phase == 1u ? vec2(0.0, 0.5) : vec2(0.5));
        w[i] = 1.0;
        p[i] = INV_TWO_PI;
        continue;
      }
      if (pc.mode == 5u) {
        x[i] = vec2(rngNext(rng), rngNext(rng));
        w[i] = 1.0;
        p[i] = INV_TWO_PI;
        continue;
      }
      float c = rngNext(rng);
      x[i] = vec2(rngNext(rng), rngNext(rng));
      w[i] = rngNext(rng);
      p[i] = rngNext(rng) * 3.0;
      if (c < 0.05) w[i] = nan;
      else if (c < 0.10) w[i] = inf;
      else if (c < 0.15) w[i] = 1e30;
      else if (c < 0.20) w[i] = 1e-30;
      else if (c < 0.25) w[i] = 0.0;
      else if (c < 0.30) x[i] = vec2(1.5, -0.2);
      else if (c < 0.35) x[i] = vec2(float(rngNext(rng) < 0.5), float(rngNext(rng) < 0.5));  // corners
      else if (c < 0.40) x[i] = vec2(0.7, 0.7);  // all in one direction for a while
      else if (c < 0.45) p[i] = nan;
      else if (c < 0.50) p[i] = 0.0;
      else if (c < 0.55) q[i] = nan;
      else if (c < 0.60) q[i] = 0.0;
      else if (c < 0.65) q[i] = -1.0;  // not a training sample
      else if (c < 0.70) q[i] = 1e30;
    }
    // Whole frames with nothing usable, and whole frames in one direction.
    if (pc.mode == 0u && f % 97u == 0u) n = 0u;
    if (pc.mode == 0u && f % 89u == 0u) {
      for (uint i = 0u; i < n; ++i) x[i] = vec2(0.25, 0.75);
    }
    if (pc.rule == 0u) state = guidingEmStep(state, x, w, p, n, 10.0, 1u);
    else {
      GuidingTraining t = trainingOf(pc.rule);
      uint count = n;
      if (pc.mode == 7u) {
        count = (n + 3u) / 4u;
        t.batchSamples = float(n);
      }
      state = guidingStepwiseStep(state, x, w, p, q, count, t);
    }
    GuidingLobe lobe = lobeOf(state);
    float kLimit = pc.rule == 0u ? 10.0 : (pc.rule == 6u ? 8.0 : GUIDING_MAX_EPOCHS);
    float maxWeight = pc.rule == 0u ? GUIDING_MAX_WEIGHT : trainingOf(pc.rule).maxWeight;
    bool ok = guidingStateFinite(state) && state.extra.y >= GUIDING_MIN_WEIGHT * 0.999 &&
              state.extra.y <= maxWeight * 1.001 && state.extra.z >= 0.0 &&
              state.extra.z <= kLimit && state.extra.w >= 0.0 &&
              isFiniteFloat(gaussianSquarePdf(lobe, lobe.mean));
    if (!ok) bad = 1.0;
  }
  results.r[id].moments = state.moments;
  results.r[id].extra = state.extra;
  results.r[id].flags = vec4(bad, 0.0, 0.0, 0.0);
}
