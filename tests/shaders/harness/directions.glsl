// Shared by sample_directions.comp and pdf_directions.comp: the distribution under test and the
// chart (a map of the hemisphere to (cos theta, phi)) its chi-square histogram is taken over.
#include "common/guiding.glsl"

layout(push_constant) uniform Constants {
  vec4 baseColorMetallic;
  vec4 woRoughness;  // wo need not be normalised
  float specular;
  uint distribution;  // DISTRIBUTION_*
  uint chart;         // CHART_*
  float chartAlpha;   // the stretch of CHART_STRETCHED_HALF_VECTOR
  uvec2 grid;         // sample_directions: x = sample count; pdf_directions: points per axis
  uint seed;
  uint pad;
  vec4 lobeMeanWeight;  // DISTRIBUTION_GUIDED: mean in the square, pi
  vec4 lobeCovariance;  // xx, xy, yy
} pc;

const uint DISTRIBUTION_BRDF = 0u;
const uint DISTRIBUTION_COSINE = 1u;
const uint DISTRIBUTION_UNIFORM = 2u;
const uint DISTRIBUTION_GUIDED = 3u;  // the guided mixture of common/guiding.glsl

GuidingLobe lobe() {
  GuidingLobe l;
  l.mean = pc.lobeMeanWeight.xy;
  l.covariance = pc.lobeCovariance.xyz;
  l.weight = pc.lobeMeanWeight.z;
  return l;
}

// Compiled with GUIDING_LOBES = K > 1: K lobes from the one above, lobe j's mean moved by
// j (0.37, 0.61) (wrapped into the square, so some sit at edges), its covariance widened by
// 1 + j / 2, and pi split unevenly (weights 1, 2, ..., K).
GuidingLobe[GUIDING_LOBES] lobes() {
  GuidingLobe ls[GUIDING_LOBES];
  float total = 0.5 * float(GUIDING_LOBES * (GUIDING_LOBES + 1));
  for (int j = 0; j < GUIDING_LOBES; ++j) {
    ls[j] = lobe();
    ls[j].mean = fract(ls[j].mean + float(j) * vec2(0.37, 0.61));
    ls[j].covariance *= 1.0 + 0.5 * float(j);
    ls[j].weight = lobe().weight * float(j + 1) / total;
  }
  return ls;
}

// (cos theta, phi) of wi itself.
const uint CHART_DIRECTION = 0u;
// (cos theta, phi) of the half vector stretched to the alpha = 1 configuration, where a GGX
// lobe of any roughness is as smooth as a cosine lobe and so can be integrated accurately.
const uint CHART_STRETCHED_HALF_VECTOR = 1u;

BrdfParams material() {
  return BrdfParams(pc.baseColorMetallic.rgb, pc.baseColorMetallic.a, pc.woRoughness.w,
                    pc.specular);
}

vec3 outgoing() { return normalize(pc.woRoughness.xyz); }

vec2 sphericalCoordinates(vec3 w) { return vec2(w.z, atan(w.y, w.x)); }

vec3 fromSphericalCoordinates(vec2 c) {
  float sinTheta = safeSqrt(1.0 - c.x * c.x);
  return vec3(sinTheta * cos(c.y), sinTheta * sin(c.y), c.x);
}

bool toChart(vec3 wi, out vec2 c) {
  c = vec2(0.0);
  if (!(wi.z > 0.0)) return false;
  if (pc.chart == CHART_DIRECTION) {
    c = sphericalCoordinates(wi);
    return true;
  }
  vec3 h = normalize(outgoing() + wi);
  c = sphericalCoordinates(normalize(vec3(h.xy / pc.chartAlpha, h.z)));
  return true;
}

// The direction at chart point c and |d omega_i / d(cos theta) d(phi)| there.
bool fromChart(vec2 c, out vec3 wi, out float jacobian) {
  wi = fromSphericalCoordinates(c);
  jacobian = 1.0;
  if (pc.chart == CHART_DIRECTION) return true;
  vec3 stretched = vec3(pc.chartAlpha * wi.xy, wi.z);
  float len = length(stretched);
  vec3 h = stretched / len;
  vec3 wo = outgoing();
  float cosThetaD = dot(wo, h);
  if (!(cosThetaD > 0.0)) return false;
  wi = reflect(-wo, h);
  // d omega_h / d omega_stretched = alpha^2 / |S h'|^3; d omega_i / d omega_h = 4 (wo.h).
  jacobian = 4.0 * cosThetaD * pc.chartAlpha * pc.chartAlpha / (len * len * len);
  return true;
}

float distributionPdf(vec3 wi) {
  if (pc.distribution == DISTRIBUTION_COSINE) return wi.z > 0.0 ? cosineHemispherePdf(wi.z) : 0.0;
  if (pc.distribution == DISTRIBUTION_UNIFORM) return wi.z >= 0.0 ? uniformHemispherePdf() : 0.0;
  if (pc.distribution == DISTRIBUTION_GUIDED) return guidedMixturePdf(lobes(), material(), outgoing(), wi);
  return brdfPdf(material(), outgoing(), wi);
}

bool sampleDistribution(vec3 u, out vec3 wi, out float pdf, out vec3 weight) {
  if (pc.distribution == DISTRIBUTION_COSINE) {
    wi = sampleCosineHemisphere(u.xy);
    pdf = cosineHemispherePdf(wi.z);
    weight = vec3(1.0);
    return pdf > 0.0;
  }
  if (pc.distribution == DISTRIBUTION_UNIFORM) {
    wi = squareToHemisphereEqualArea(u.xy);
    pdf = uniformHemispherePdf();
    weight = vec3(1.0);
    return true;
  }
  if (pc.distribution == DISTRIBUTION_GUIDED) {
    bool guided;
    bool ok = sampleGuidedMixture(lobes(), material(), outgoing(), u, wi, pdf, guided);
    weight = ok ? brdfEvalCos(material(), outgoing(), wi) / pdf : vec3(0.0);
    return ok;
  }
  return brdfSample(material(), outgoing(), u, wi, pdf, weight);
}
