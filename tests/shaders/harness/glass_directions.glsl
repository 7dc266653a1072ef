// Shared by glass_sample.comp and glass_pdf.comp: the distribution under test (the rough
// dielectric of common/dielectric.glsl, or the whole BSDF mixture of common/bsdf.glsl) and the
// chart over the full sphere of directions its chi-square histogram is taken over. Chart
// points are (u, phi), u in [0, 1], phi in [-pi, pi].
#include "common/bsdf.glsl"

layout(push_constant) uniform Constants {
  vec4 baseColorMetallic;  // the glass's tint is the base colour
  vec4 woEta;              // wo (need not be normalised), eta
  float roughness;
  float specular;
  float transmission;  // DISTRIBUTION_BSDF only
  uint distribution;   // DISTRIBUTION_*
  uint chart;          // CHART_*
  uint seed;
  uvec2 grid;  // glass_sample: x = sample count; glass_pdf: points per axis
} pc;

const uint DISTRIBUTION_DIELECTRIC = 0u;
const uint DISTRIBUTION_BSDF = 1u;

// u = (1 + cos theta) / 2 of wi itself: the lower half is transmission.
const uint CHART_SPHERE = 0u;
// The half vector stretched to the alpha = 1 configuration, where a GGX lobe of any roughness
// is as smooth as a cosine lobe: u in [0, 1/2) holds reflection's (u = cos theta / 2), u in
// [1/2, 1] transmission's (u = (1 + cos theta) / 2).
const uint CHART_STRETCHED_HALF_VECTORS = 1u;

vec3 outgoing() { return normalize(pc.woEta.xyz); }

DielectricParams glass() {
  return DielectricParams(pc.baseColorMetallic.rgb, pc.roughness, pc.woEta.w);
}

BsdfParams bsdf() {
  BrdfParams brdf = BrdfParams(pc.baseColorMetallic.rgb, pc.baseColorMetallic.a, pc.roughness,
                               pc.specular);
  return bsdfOf(brdf, pc.transmission, pc.woEta.w);
}

float chartAlpha() { return ggxAlpha(pc.roughness); }

void evaluateDistribution(vec3 wi, out vec3 value, out float pdf) {
  if (pc.distribution == DISTRIBUTION_BSDF) {
    vec3 diffuse, specular;
    bsdfEvaluate(bsdf(), outgoing(), wi, diffuse, specular, pdf);
    value = diffuse + specular;
    return;
  }
  dielectricEvaluate(glass(), outgoing(), wi, value, pdf);
}

float distributionPdf(vec3 wi) {
  vec3 value;
  float pdf;
  evaluateDistribution(wi, value, pdf);
  return pdf;
}

bool sampleDistribution(vec3 u, out vec3 wi, out float pdf, out vec3 weight, out bool delta) {
  if (pc.distribution == DISTRIBUTION_BSDF)
    return bsdfSample(bsdf(), outgoing(), u, wi, pdf, weight, delta);
  return dielectricSample(glass(), outgoing(), u, wi, pdf, weight, delta);
}

vec3 fromSpherical(float cosTheta, float phi) {
  float sinTheta = safeSqrt(1.0 - cosTheta * cosTheta);
  return vec3(sinTheta * cos(phi), sinTheta * sin(phi), cosTheta);
}

bool toChart(vec3 wi, out vec2 c) {
  c = vec2(0.0);
  if (wi.z == 0.0) return false;
  if (pc.chart == CHART_SPHERE) {
    c = vec2(0.5 * (1.0 + wi.z), atan(wi.y, wi.x));
    return true;
  }
  vec3 wo = outgoing();
  vec3 h;
  if (wi.z > 0.0) {
    h = normalize(wo + wi);
  } else if (!transmissionHalfVector(wo, wi, glass().eta, h)) {
    return false;
  }
  vec3 s = normalize(vec3(h.xy / chartAlpha(), h.z));
  c = vec2(wi.z > 0.0 ? 0.5 * s.z : 0.5 * (1.0 + s.z), atan(s.y, s.x));
  return true;
}

// The direction at chart point c and |d omega_i / du dphi| there.
bool fromChart(vec2 c, out vec3 wi, out float jacobian) {
  if (pc.chart == CHART_SPHERE) {
    wi = fromSpherical(2.0 * c.x - 1.0, c.y);
    jacobian = 2.0;
    return true;
  }
  bool transmitted = c.x >= 0.5;
  vec3 s = fromSpherical(transmitted ? 2.0 * c.x - 1.0 : 2.0 * c.x, c.y);
  float alpha = chartAlpha();
  vec3 stretched = vec3(alpha * s.xy, s.z);
  float len = length(stretched);
  vec3 h = stretched / len;
  vec3 wo = outgoing();
  wi = vec3(0.0, 0.0, 1.0);
  jacobian = 0.0;
  if (!(dot(wo, h) > 0.0)) return false;
  // d omega_h / d omega_stretched = alpha^2 / |S h'|^3, and d(cos theta) = 2 du.
  float perHalfVector = 2.0 * alpha * alpha / (len * len * len);
  if (!transmitted) {
    wi = reflect(-wo, h);
    if (!(wi.z > 0.0)) return false;
    jacobian = perHalfVector * 4.0 * dot(wo, h);
    return true;
  }
  float eta = dielectricSanitized(glass()).eta;
  if (!refractThrough(wo, h, eta, wi) || !(wi.z < 0.0)) return false;
  jacobian = perHalfVector / transmissionJacobian(wo, wi, h, eta);
  return isFiniteFloat(jacobian);
}
