#version 460
// One pixel's guide, for the viewer's inspector (docs/viewer.md): its lobes, its BRDF, the
// VPLs of its 5x5 window as its training re-targets them, and the densities over a
// PROBE_GRID x PROBE_GRID grid of the concentric square, from the same functions the trace
// samples with. Layout of `probe` (vec4s), mirrored by GuideDebug.h:
//   [0] pixel x, y, lobes, 1 when the pixel has a surface (else the rest is zero)
//   [1] shading normal xyz, roughness        [2] base colour rgb, metallic
//   [3] wo in the pixel's frame, specular
//   [4 + 2j], [5 + 2j], j < 4: mean x, y, pi, k; covariance xx, xy, yy, 1 when finite
//   [12 + 2i], [13 + 2i], i < 25 (window order, row by row): square x, y (-1: below the
//       hemisphere), luminance of Li, VPL flags; training weight (target / pdf), the pdf it
//       was generated with as seen from this pixel, the BRDF's pdf, cos theta
//   [62 + row * PROBE_GRID + column]: at the cell's centre, square densities of the lobes
//       (sum pi_j N_j), of the BRDF (its solid-angle pdf x 2 pi), of the whole mixture, and the
//       luminance of brdf cos (the BRDF's shape without its sampling)
#include "GuideDebug/guide_debug.glsl"
#include "common/color.glsl"

layout(local_size_x = 8, local_size_y = 8) in;

layout(binding = 12, std430) writeonly buffer Probe { vec4 p[]; } probe;

const uint PROBE_GRID = 32u;
const uint PROBE_VPLS = 12u;
const uint PROBE_DENSITIES = 62u;

void main() {
  uvec2 cell = gl_GlobalInvocationID.xy;
  uint thread = cell.y * PROBE_GRID + cell.x;
  ivec2 pixel = pc.probePixel;
  ivec2 size = ivec2(frameData.frameInfo.xy);
  bool inside = all(greaterThanEqual(pixel, ivec2(0))) && all(lessThan(pixel, size));
  vec4 position = inside ? imageLoad(posW, pixel) : vec4(0.0);
  if (!inside || position.w == 0.0) {
    for (uint i = thread; i < PROBE_DENSITIES + PROBE_GRID * PROBE_GRID; i += PROBE_GRID * PROBE_GRID)
      probe.p[i] = vec4(0.0);
    if (thread == 0u) probe.p[0] = vec4(vec2(pixel), float(GUIDING_LOBES), 0.0);
    return;
  }
  vec3 x = position.xyz;
  vec3 n = normalize(imageLoad(normW, pixel).xyz);
  mat3 frame = hemisphereFrame(n);
  vec3 wo = transpose(frame) * normalize(frameData.cameraPosition.xyz - x);
  wo = normalize(vec3(wo.xy, max(wo.z, 1e-4)));  // as the trace and the training clamp it
  BrdfParams m = brdfAt(pixel);
  GuidingLobe lobes[GUIDING_LOBES];
  for (int j = 0; j < GUIDING_LOBES; ++j) lobes[j] = lobeOf(guidingStateAt(pixel, j));

  if (thread == 0u) {
    probe.p[0] = vec4(vec2(pixel), float(GUIDING_LOBES), 1.0);
    probe.p[1] = vec4(n, m.roughness);
    probe.p[2] = vec4(m.baseColor, m.metallic);
    probe.p[3] = vec4(wo, m.specular);
    for (int j = 0; j < 4; ++j) {
      vec4 a = vec4(0.0), b = vec4(0.0);
      if (j < GUIDING_LOBES) {
        GuidingState s = guidingStateAt(pixel, j);
        a = vec4(lobes[j].mean, lobes[j].weight, s.extra.z);
        b = vec4(lobes[j].covariance, guidingStateFinite(s) ? 1.0 : 0.0);
      }
      probe.p[4 + 2 * j] = a;
      probe.p[5 + 2 * j] = b;
    }
  }
  if (thread < 25u) {
    // The window's VPL at this offset, re-targeted to this pixel as MixtureTrain does.
    ivec2 q = clamp(pixel + ivec2(int(thread % 5u) - 2, int(thread / 5u) - 2), ivec2(0), size - 1);
    Vpl vpl = vpls.v[uint(q.y) * uint(size.x) + uint(q.x)];
    uint flags = floatBitsToUint(vpl.radianceFlags.w);
    vec4 a = vec4(-1.0, -1.0, luminance(vpl.radianceFlags.rgb), uintBitsToFloat(flags));
    vec4 b = vec4(0.0);
    if ((flags & VPL_VALID) != 0u) {
      vec3 direction;
      float pdf = vpl.positionPdf.w;
      bool usable = true;
      if ((flags & VPL_ESCAPED) != 0u) {
        direction = vpl.positionPdf.xyz;
      } else {
        vec3 toHit = vpl.positionPdf.xyz - x;
        usable = dot(toHit, toHit) > 0.0;
        direction = usable ? normalize(toHit) : n;
        if (q != pixel)
          pdf = retargetedPdf(pdf, imageLoad(posW, q).xyz, x, vpl.positionPdf.xyz,
                              vpl.normalPdf.xyz);
      }
      vec3 wi = transpose(frame) * direction;
      if (usable && wi.z > 0.0) {
        a.xy = hemisphereToSquareEqualArea(wi);
        float target = luminance(vpl.radianceFlags.rgb * brdfEvalCos(m, wo, wi));
        b = vec4(pdf > 0.0 ? target / pdf : 0.0, pdf, brdfPdf(m, wo, wi), wi.z);
      }
    }
    probe.p[PROBE_VPLS + 2u * thread] = a;
    probe.p[PROBE_VPLS + 2u * thread + 1u] = b;
  }
  if (all(lessThan(cell, uvec2(PROBE_GRID)))) {
    vec2 square = (vec2(cell) + 0.5) / float(PROBE_GRID);
    vec3 wi = squareToHemisphereEqualArea(square);
    float lobeDensity = 0.0;
    for (int j = 0; j < GUIDING_LOBES; ++j) {
      lobeDensity += lobes[j].weight * gaussianSquarePdf(lobes[j], square);
    }
    float brdfDensity = brdfPdf(m, wo, wi) * TWO_PI;
    float mixture = guidedMixturePdf(lobes, m, wo, wi) * TWO_PI;
    probe.p[PROBE_DENSITIES + thread] =
        vec4(lobeDensity, brdfDensity, mixture, luminance(brdfEvalCos(m, wo, wi)));
  }
}
