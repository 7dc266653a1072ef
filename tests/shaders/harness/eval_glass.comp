#version 460
// Evaluates and samples the dielectric and the whole BSDF at given parameters, directions and
// random numbers, and the dielectric Fresnel term at wo.z.
#include "common/bsdf.glsl"

layout(local_size_x = 64) in;

struct Query {
  vec4 baseColorMetallic;
  vec4 roughnessEtaTransmission;  // roughness, eta, transmission, specular
  vec4 wo;
  vec4 wi;
  vec4 u;
};

struct Result {
  vec4 dielectricValuePdf;     // dielectricEvaluate(wo, wi)
  vec4 dielectricSampleWiPdf;  // dielectricSample(wo, u)
  vec4 dielectricSampleWeightOk;
  vec4 bsdfValuePdf;           // bsdfEvaluate(wo, wi), diffuse + specular
  vec4 bsdfSampleWiPdf;        // bsdfSample(wo, u)
  vec4 bsdfSampleWeightOk;
  vec4 fresnelDelta;           // fresnelDielectric(wo.z, eta), dielectric delta, bsdf delta
};

layout(std430, binding = 0) readonly buffer Queries { Query items[]; } queries;
layout(std430, binding = 1) writeonly buffer Results { Result items[]; } results;

layout(push_constant) uniform Constants { uint count; } pc;

void main() {
  uint i = gl_GlobalInvocationID.x;
  if (i >= pc.count) return;
  Query q = queries.items[i];
  vec4 r4 = q.roughnessEtaTransmission;
  DielectricParams g = DielectricParams(q.baseColorMetallic.rgb, r4.x, r4.y);
  BsdfParams b = bsdfOf(BrdfParams(q.baseColorMetallic.rgb, q.baseColorMetallic.a, r4.x, r4.w),
                        r4.z, r4.y);
  Result r;
  vec3 value;
  float pdf;
  dielectricEvaluate(g, q.wo.xyz, q.wi.xyz, value, pdf);
  r.dielectricValuePdf = vec4(value, pdf);
  vec3 wi, weight;
  bool delta, bsdfDelta;
  bool ok = dielectricSample(g, q.wo.xyz, q.u.xyz, wi, pdf, weight, delta);
  r.dielectricSampleWiPdf = vec4(wi, pdf);
  r.dielectricSampleWeightOk = vec4(weight, ok ? 1.0 : 0.0);
  vec3 diffuse, specular;
  bsdfEvaluate(b, q.wo.xyz, q.wi.xyz, diffuse, specular, pdf);
  r.bsdfValuePdf = vec4(diffuse + specular, pdf);
  ok = bsdfSample(b, q.wo.xyz, q.u.xyz, wi, pdf, weight, bsdfDelta);
  r.bsdfSampleWiPdf = vec4(wi, pdf);
  r.bsdfSampleWeightOk = vec4(weight, ok ? 1.0 : 0.0);
  r.fresnelDelta = vec4(fresnelDielectric(q.wo.z, r4.y), delta ? 1.0 : 0.0, bsdfDelta ? 1.0 : 0.0, 0.0);
  results.items[i] = r;
}
