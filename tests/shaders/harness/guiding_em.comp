#version 460
// Runs guidingEmStep for many frames per thread. Mode 0: hostile inputs (NaN, Inf, huge and
// tiny weights, points outside and on the square's edges); mode 1: samples of a known
// Gaussian with a uniform BRDF, to check EM finds it.
#include "common/guiding.glsl"
#include "common/random.glsl"

layout(local_size_x = 64) in;
struct Result { vec4 moments; vec4 extra; vec4 flags; };  // flags: x = 1 if ever non-finite or out of range
layout(std430, binding = 0) writeonly buffer Results { Result r[]; } results;
layout(push_constant) uniform Constants { uint threads; uint frames; uint mode; uint pad; } pc;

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
    uint n = guidingSampleCount(state.extra.z, 10.0);
    for (uint i = 0u; i < GUIDING_MAX_SAMPLES; ++i) {
      if (pc.mode == 1u) {
        // N((0.3, 0.6), diag(0.01, 0.004)) by Box-Muller, clamped into the square.
        float r = sqrt(-2.0 * log(max(1.0 - rngNext(rng), 1e-30))), a = TWO_PI * rngNext(rng);
        x[i] = clamp(vec2(0.3, 0.6) + vec2(0.1, 0.063) * r * vec2(cos(a), sin(a)), 0.0, 1.0);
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
    }
    // Whole frames with nothing usable, and whole frames in one direction.
    if (pc.mode == 0u && f % 97u == 0u) n = 0u;
    if (pc.mode == 0u && f % 89u == 0u) {
      for (uint i = 0u; i < n; ++i) x[i] = vec2(0.25, 0.75);
    }
    state = guidingEmStep(state, x, w, p, n, 10.0, 1u);
    GuidingLobe lobe = lobeOf(state);
    bool ok = guidingStateFinite(state) && state.extra.y >= GUIDING_MIN_WEIGHT * 0.999 &&
              state.extra.y <= GUIDING_MAX_WEIGHT * 1.001 && state.extra.z >= 0.0 &&
              state.extra.z <= 10.0 && isFiniteFloat(gaussianSquarePdf(lobe, lobe.mean));
    if (!ok) bad = 1.0;
  }
  results.r[id].moments = state.moments;
  results.r[id].extra = state.extra;
  results.r[id].flags = vec4(bad, 0.0, 0.0, 0.0);
}
