// Π, the VPL buffer: per pixel, what the first bounce found. GuidedPathTrace writes it,
// MixtureTrain learns from it (its own pixel's and, re-targeted, its neighbours').
#ifndef GUIDEGRAPH_VPL_GLSL
#define GUIDEGRAPH_VPL_GLSL

struct Vpl {
  vec4 positionPdf;    // y, the next hit (the direction when escaped); w: the BRDF's
                       // solid-angle pdf of the direction at x
  vec4 radianceFlags;  // Li(x, wi) estimated along the path; w: VPL_* bits
  vec4 normalPdf;      // the geometric normal at y (0 when escaped); w: the pdf the direction
                       // was sampled with (the mixture's when guided)
};
const uint VPL_VALID = 1u;
const uint VPL_BRDF_SAMPLED = 2u;  // the BRDF component generated the direction
const uint VPL_ESCAPED = 4u;       // no hit: positionPdf.xyz is a direction
const uint VPL_BYTES = 48u;

#endif
