#version 460
// One sample per thread from the glass distribution under test, with what the tests compare.
#include "common/random.glsl"
#include "glass_directions.glsl"

layout(local_size_x = 64) in;

struct SampleRecord {
  vec4 wiPdf;        // the sample and its pdf as returned
  vec4 weightValid;  // weight, 1 if the sampler accepted the sample
  vec4 evalPdf;      // the distribution's value f |cos| and pdf at wi, re-evaluated
  vec4 chartDelta;   // chart point, 1 if it has one, 1 if the sample was a delta
};

layout(std430, binding = 0) writeonly buffer Samples { SampleRecord records[]; } samples;

void main() {
  uint i = gl_GlobalInvocationID.x;
  if (i >= pc.grid.x) return;
  Rng rng = rngInit(uvec2(i, 0u), 0u, pc.seed);
  vec3 u = vec3(rngNext(rng), rngNext(rng), rngNext(rng));
  vec3 wi, weight;
  float pdf;
  bool delta;
  bool valid = sampleDistribution(u, wi, pdf, weight, delta);
  vec3 value;
  float evaluatedPdf;
  evaluateDistribution(wi, value, evaluatedPdf);
  vec2 c;
  bool charted = valid && !delta && toChart(wi, c);
  SampleRecord r;
  r.wiPdf = vec4(wi, pdf);
  r.weightValid = vec4(weight, valid ? 1.0 : 0.0);
  r.evalPdf = vec4(value, evaluatedPdf);
  r.chartDelta = vec4(charted ? c : vec2(0.0), charted ? 1.0 : 0.0, delta ? 1.0 : 0.0);
  samples.records[i] = r;
}
