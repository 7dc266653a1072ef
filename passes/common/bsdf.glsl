// The path tracer's whole surface model: glTF's metal-rough BRDF (brdf.glsl) blended with a
// rough dielectric (dielectric.glsl) by KHR_materials_transmission. In glTF the transmission
// replaces the dielectric base's diffuse lobe and leaves the metal alone:
//
//   f = metallic metal + (1 - metallic) ((1 - t) opaqueDielectric + t glass)
//     = (1 - w) brdf(metallic / (1 - w)) + w glass,   w = t (1 - metallic)
//
// so the mixture is two lobes, the opaque BRDF with a renormalised metallic and the glass,
// sampled by w. With transmission 0 every function here returns what the BRDF's does.
#ifndef GUIDEGRAPH_BSDF_GLSL
#define GUIDEGRAPH_BSDF_GLSL

#include "brdf.glsl"
#include "dielectric.glsl"

struct BsdfParams {
  BrdfParams brdf;
  float transmission;  // [0, 1]
  float eta;           // the index beyond the surface over the index on wo's side
};

BsdfParams bsdfOf(BrdfParams brdf, float transmission, float eta) {
  BsdfParams p;
  p.brdf = brdf;
  p.transmission = transmission;
  p.eta = eta;
  return p;
}

// The glass lobe's share w.
float bsdfGlassWeight(BsdfParams p) {
  float t = isNanFloat(p.transmission) ? 0.0 : clamp(p.transmission, 0.0, 1.0);
  return t * (1.0 - clamp(p.brdf.metallic, 0.0, 1.0));
}

bool bsdfTransmits(BsdfParams p) { return bsdfGlassWeight(p) > 0.0; }

BrdfParams bsdfOpaquePart(BsdfParams p) {
  BrdfParams m = p.brdf;
  float w = bsdfGlassWeight(p);
  if (w > 0.0 && w < 1.0) m.metallic = clamp(m.metallic / (1.0 - w), 0.0, 1.0);
  return m;
}

DielectricParams bsdfGlassPart(BsdfParams p) {
  DielectricParams g;
  g.tint = p.brdf.baseColor;
  g.roughness = p.brdf.roughness;
  g.eta = p.eta;
  return g;
}

// Value (f |cos_i|, split as the BRDF splits it; the glass counts as specular) and sampling
// density of the lobes that are not deltas.
void bsdfEvaluate(BsdfParams p, vec3 wo, vec3 wi, out vec3 diffuse, out vec3 specular,
                  out float pdf) {
  float w = bsdfGlassWeight(p);
  brdfEvaluate(bsdfOpaquePart(p), wo, wi, diffuse, specular, pdf);
  if (!(w > 0.0)) return;
  vec3 glass;
  float glassPdf;
  dielectricEvaluate(bsdfGlassPart(p), wo, wi, glass, glassPdf);
  diffuse *= 1.0 - w;
  specular = (1.0 - w) * specular + w * glass;
  pdf = mix(pdf, glassPdf, w);
}

vec3 bsdfEvalCos(BsdfParams p, vec3 wo, vec3 wi) {
  vec3 diffuse, specular;
  float pdf;
  bsdfEvaluate(p, wo, wi, diffuse, specular, pdf);
  return diffuse + specular;
}

float bsdfPdf(BsdfParams p, vec3 wo, vec3 wi) {
  vec3 diffuse, specular;
  float pdf;
  bsdfEvaluate(p, wo, wi, diffuse, specular, pdf);
  return pdf;
}

// Picks the glass with u.z < w (u.z is then rescaled to [0, 1) for the lobe's own choice),
// else the opaque BRDF. A delta sample (`delta`) has the probability of its event as pdf and
// its value over that as weight; any other has the mixture's pdf and f cos / pdf.
bool bsdfSample(BsdfParams p, vec3 wo, vec3 u, out vec3 wi, out float pdf, out vec3 weight,
                out bool delta) {
  delta = false;
  float w = bsdfGlassWeight(p);
  if (!(w > 0.0)) return brdfSample(p.brdf, wo, u, wi, pdf, weight);
  bool glass = u.z < w;
  u.z = glass ? u.z / w : (u.z - w) / (1.0 - w);
  u.z = min(u.z, 0.99999994);
  if (glass) {
    bool ok = dielectricSample(bsdfGlassPart(p), wo, u, wi, pdf, weight, delta);
    if (!ok || delta) {
      pdf *= w;
      return ok;
    }
  } else {
    vec3 ignored;
    if (!brdfSample(bsdfOpaquePart(p), wo, u, wi, pdf, ignored)) return false;
  }
  vec3 diffuse, specular;
  bsdfEvaluate(p, wo, wi, diffuse, specular, pdf);
  if (!(pdf > 0.0)) {
    pdf = 0.0;
    weight = vec3(0.0);
    return false;
  }
  weight = (diffuse + specular) / pdf;
  return true;
}

#endif
