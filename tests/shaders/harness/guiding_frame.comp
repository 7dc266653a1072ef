#version 460
// Mode 0: guidingChangeFrame on each case, with the world directions of the old and new means
// and, as ground truth for the covariance, the empirical covariance of 4096 samples of the old
// Gaussian mapped point by point into the new square. Mode 1: retargetedPdf on each case.
#include "common/guiding.glsl"
#include "common/random.glsl"

layout(local_size_x = 64) in;
struct Case { vec4 a; vec4 b; vec4 c; vec4 d; };
struct Result { vec4 moments; vec4 extra; vec4 directions; vec4 flags; vec4 empirical; };
layout(std430, binding = 0) readonly buffer Cases { Case c[]; } cases;
layout(std430, binding = 1) writeonly buffer Results { Result r[]; } results;
layout(push_constant) uniform Constants { uint count; uint mode; uint pad0; uint pad1; } pc;

void main() {
  uint id = gl_GlobalInvocationID.x;
  if (id >= pc.count) return;
  Case k = cases.c[id];
  Result res;
  res.moments = res.extra = res.directions = res.flags = res.empirical = vec4(0.0);
  if (pc.mode == 1u) {
    // a: source + pdf, b: x, c: y, d: normal at y.
    res.flags.x = retargetedPdf(k.a.w, k.a.xyz, k.b.xyz, k.c.xyz, k.d.xyz);
    results.r[id] = res;
    return;
  }
  // a: old normal, b: new normal, c: moments, d: E[XY], pi, k, 0.
  GuidingState s = GuidingState(k.c, k.d);
  GuidingState before = s;
  bool ok = guidingChangeFrame(s, k.a.xyz, k.b.xyz);
  res.moments = s.moments;
  res.extra = s.extra;
  res.flags.x = ok ? 1.0 : 0.0;
  res.flags.y = guidingStateFinite(s) ? 1.0 : 0.0;
  res.flags.z = (!ok && s.moments == before.moments && s.extra == before.extra) ? 1.0 : 0.0;
  mat3 oldFrame = hemisphereFrame(k.a.xyz), newFrame = hemisphereFrame(k.b.xyz);
  vec3 oldDir = oldFrame * squareToHemisphereEqualArea(clamp(before.moments.xy, 0.0, 1.0));
  vec3 newDir = newFrame * squareToHemisphereEqualArea(clamp(s.moments.xy, 0.0, 1.0));
  res.directions.x = dot(oldDir, newDir);
  if (ok) {
    vec3 c = momentCovariance(before);
    float l11 = sqrt(c.x), l21 = l11 > 0.0 ? c.y / l11 : 0.0;
    float l22 = sqrt(max(c.z - l21 * l21, 0.0));
    Rng rng = rngInit(uvec2(id, 7u), 0u, 5u);
    vec2 sum = vec2(0.0);
    vec3 sum2 = vec3(0.0);
    float n = 0.0;
    for (int i = 0; i < 4096; ++i) {
      float r = sqrt(-2.0 * log(max(1.0 - rngNext(rng), 1e-30))), a = TWO_PI * rngNext(rng);
      vec2 z = r * vec2(cos(a), sin(a));
      vec2 x = before.moments.xy + vec2(l11 * z.x, l21 * z.x + l22 * z.y);
      if (any(lessThan(x, vec2(0.0))) || any(greaterThan(x, vec2(1.0)))) continue;
      vec2 y;
      if (!squareToOtherFrame(x, oldFrame, newFrame, y)) continue;
      sum += y;
      sum2 += vec3(y.x * y.x, y.x * y.y, y.y * y.y);
      n += 1.0;
    }
    vec2 mean = sum / max(n, 1.0);
    res.empirical = vec4(sum2.x / n - mean.x * mean.x, sum2.y / n - mean.x * mean.y,
                         sum2.z / n - mean.y * mean.y, n);
  }
  results.r[id] = res;
}
