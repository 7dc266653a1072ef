// A rough dielectric interface (glass) in the local shading frame: z is the shading normal on
// the side of wo, wo and wi are unit vectors pointing away from the surface, wo.z > 0.
// Reflection has wi.z > 0, transmission wi.z < 0.
//
//   reflection   F(wo.h) D(h) G2 / (4 |cos_o| |cos_i|),                  h = normalize(wo + wi)
//   transmission (1 - F) tint D G2 |wo.h| |wi.h| / (|cos_o| |cos_i| (wo.h + eta wi.h)^2),
//                                                                     h = -(wo + eta wi), flipped up
//
// after Walter et al. 2007 ("Microfacet Models for Refraction through Rough Surfaces") with the
// height-correlated Smith G2 and visible-normal sampling, as pbrt-v4's DielectricBxDF. eta is
// the index beyond the surface over the index on wo's side. Transmission is written for
// radiance (traced from the camera): it carries pbrt's 1 / eta^2, so radiance entering glass is
// compressed into the narrower cone and expands again on the way out.
//
// Below a roughness of ~0.03 (alpha at GGX_MIN_ALPHA) and for index-matched interfaces the
// interface is smooth: a delta reflection and a delta refraction (or a straight pass-through),
// which evaluation never sees (value and pdf 0) and sampling marks with `delta`.
#ifndef GUIDEGRAPH_DIELECTRIC_GLSL
#define GUIDEGRAPH_DIELECTRIC_GLSL

#include "brdf.glsl"

struct DielectricParams {
  vec3 tint;        // transmission colour, [0, 1] (glTF: the base colour)
  float roughness;  // perceptual; alpha = roughness^2
  float eta;        // > 0, or 0: Fresnel is 1 everywhere (glTF's ior 0)
};

// |eta - 1| below this is an interface that light does not see.
const float DIELECTRIC_INDEX_MATCHED = 1e-4;

// Fresnel reflectance of unpolarised light for a dielectric interface with relative index eta,
// at the incident angle's cosine (clamped to [0, 1]). 1 under total internal reflection and
// for eta 0.
float fresnelDielectric(float cosThetaI, float eta) {
  if (!(eta > 0.0)) return 1.0;
  float c = clamp(cosThetaI, 0.0, 1.0);
  float sin2ThetaT = (1.0 - c * c) / (eta * eta);
  if (sin2ThetaT >= 1.0) return 1.0;
  float cosThetaT = sqrt(1.0 - sin2ThetaT);
  float perpendicular = (c - eta * cosThetaT) / (c + eta * cosThetaT);
  float parallel = (eta * c - cosThetaT) / (eta * c + cosThetaT);
  return 0.5 * (perpendicular * perpendicular + parallel * parallel);
}

bool dielectricIndexMatched(float eta) { return abs(eta - 1.0) < DIELECTRIC_INDEX_MATCHED; }

bool dielectricIsSmooth(DielectricParams p) {
  return sqr(clamp(p.roughness, 0.0, 1.0)) <= GGX_MIN_ALPHA || dielectricIndexMatched(p.eta);
}

DielectricParams dielectricSanitized(DielectricParams p) {
  p.tint = clamp(p.tint, 0.0, 1.0);
  p.roughness = clamp(p.roughness, 0.0, 1.0);
  p.eta = isFiniteFloat(p.eta) ? clamp(p.eta, 0.0, 1e4) : 1.5;
  if (p.eta > 0.0 && p.eta < 1e-4) p.eta = 1e-4;
  return p;
}

// Refracts wo through the microfacet h (wo.h > 0) into the far side; false under total
// internal reflection.
bool refractThrough(vec3 wo, vec3 h, float eta, out vec3 wi) {
  wi = vec3(0.0);
  if (!(eta > 0.0)) return false;
  float cosThetaI = dot(wo, h);
  float sin2ThetaT = max(1.0 - cosThetaI * cosThetaI, 0.0) / (eta * eta);
  if (sin2ThetaT >= 1.0) return false;
  float cosThetaT = sqrt(1.0 - sin2ThetaT);
  wi = normalize(-wo / eta + (cosThetaI / eta - cosThetaT) * h);
  return true;
}

// The microfacet normal that refracts wo into wi (wi.z < 0), on the side of wo; false where no
// microfacet can (the directions are on the same side of it, or eta is 1).
bool transmissionHalfVector(vec3 wo, vec3 wi, float eta, out vec3 h) {
  h = -(wo + eta * wi);
  float len2 = dot(h, h);
  if (!(len2 > 1e-12)) return false;
  h *= inversesqrt(len2);
  if (h.z < 0.0) h = -h;
  return dot(wo, h) > 0.0 && dot(wi, h) < 0.0;
}

// |d omega_h / d omega_i| for refraction: eta^2 |wi.h| / (wo.h + eta wi.h)^2.
float transmissionJacobian(vec3 wo, vec3 wi, vec3 h, float eta) {
  float denominator = dot(wo, h) + eta * dot(wi, h);
  return eta * eta * abs(dot(wi, h)) / (denominator * denominator);
}

// The rough interface's value f |cos_i| and the density of dielectricSample's directions. Both
// zero for a smooth interface (only delta directions carry light) and for wo.z <= 0.
void dielectricEvaluate(DielectricParams p, vec3 wo, vec3 wi, out vec3 value, out float pdf) {
  value = vec3(0.0);
  pdf = 0.0;
  p = dielectricSanitized(p);
  if (!(wo.z > 0.0) || wi.z == 0.0 || dielectricIsSmooth(p)) return;
  float alpha = ggxAlpha(p.roughness);
  if (wi.z > 0.0) {
    vec3 h = normalize(wo + wi);
    float fresnel = fresnelDielectric(dot(wo, h), p.eta);
    value = vec3(fresnel * ggxD(h, alpha) * ggxVisibility(wo, wi, alpha) * wi.z);
    pdf = fresnel * ggxReflectionPdf(wo, h, alpha);
    return;
  }
  vec3 h;
  if (!transmissionHalfVector(wo, wi, p.eta, h)) return;
  float transmitted = 1.0 - fresnelDielectric(dot(wo, h), p.eta);
  if (!(transmitted > 0.0)) return;
  vec3 below = vec3(wi.xy, -wi.z);
  float jacobian = transmissionJacobian(wo, wi, h, p.eta);
  float d = ggxD(h, alpha);
  // f |cos_i| = (1 - F) D G2 |wo.h| |wi.h| / (wo.z (wo.h + eta wi.h)^2)
  //           = (1 - F) D G2 |wo.h| jacobian / (eta^2 wo.z).
  value = p.tint *
          (transmitted * d * ggxG2(wo, below, alpha) * dot(wo, h) * jacobian / (p.eta * p.eta * wo.z));
  pdf = transmitted * ggxVisibleNormalPdf(wo, h, alpha) * jacobian;
  if (!isFiniteVec(value) || !isFiniteFloat(pdf)) {
    value = vec3(0.0);
    pdf = 0.0;
  }
}

// Samples the interface: a visible normal, then reflection with probability F(wo.h), else
// refraction. For a smooth interface the sample is a delta: `delta` is set, pdf is the
// probability of the chosen event and weight its value over it. False (zero pdf and weight)
// when wo is below the surface or the sample leaves on the wrong side.
bool dielectricSample(DielectricParams p, vec3 wo, vec3 u, out vec3 wi, out float pdf,
                      out vec3 weight, out bool delta) {
  wi = vec3(0.0, 0.0, 1.0);
  pdf = 0.0;
  weight = vec3(0.0);
  delta = false;
  if (!(wo.z > 0.0)) return false;
  p = dielectricSanitized(p);
  if (dielectricIsSmooth(p)) {
    delta = true;
    if (dielectricIndexMatched(p.eta)) {
      wi = -wo;
      pdf = 1.0;
      weight = p.tint;
      return true;
    }
    float fresnel = fresnelDielectric(wo.z, p.eta);
    if (u.z < fresnel) {
      wi = vec3(-wo.xy, wo.z);
      pdf = fresnel;
      weight = vec3(1.0);
      return true;
    }
    if (!refractThrough(wo, vec3(0.0, 0.0, 1.0), p.eta, wi) || !(wi.z < 0.0)) return false;
    pdf = 1.0 - fresnel;
    weight = p.tint / (p.eta * p.eta);
    return true;
  }
  vec3 h = ggxSampleVisibleNormal(wo, ggxAlpha(p.roughness), u.xy);
  float fresnel = fresnelDielectric(dot(wo, h), p.eta);
  if (u.z < fresnel) {
    wi = normalize(reflect(-wo, h));
    if (!(wi.z > 0.0)) return false;
  } else if (!refractThrough(wo, h, p.eta, wi) || !(wi.z < 0.0)) {
    return false;
  }
  vec3 value;
  dielectricEvaluate(p, wo, wi, value, pdf);
  if (!(pdf > 0.0)) {
    pdf = 0.0;
    return false;
  }
  weight = value / pdf;
  return true;
}

#endif
