#version 460
// One pixel's guide, for the viewer's inspector (docs/viewer.md): its lobes, its BRDF, the
// VPLs of its 5x5 window as its training re-targets them, and the densities over a
// PROBE_GRID x PROBE_GRID grid of the concentric square, from the same functions the trace
// samples with. Layout of `probe` (vec4s), mirrored by GuideDebug.h:
//   [0] pixel x, y, lobes, 1 when the pixel has a surface (else the rest is zero)
//   [1] shading normal xyz, roughness        [2] base colour rgb, metallic
//   [3] wo in the pixel's frame, specular
//   [4 + 2j], [5 + 2j], j < 4: mean x, y, pi, k; covariance xx, xy, yy, 1 when finite
//   [12 + 3i], [13 + 3i], [14 + 3i], i < 25 (window order, row by row): square x, y (-1:
//       invalid or below the hemisphere), luminance of Li, VPL flags; training weight
//       (target / pdf), the pdf it was generated with as seen from this pixel, the BRDF's pdf,
//       0; the direction in the pixel's frame (z: the normal), 0
//   [87 + row * PROBE_GRID + column], the square at the cell's centre: densities (square
//       measure) of the lobes (sum pi_j N_j), of the BRDF (its solid-angle pdf x 2 pi), of the
//       whole mixture, and the luminance of brdf cos (the BRDF's shape, per unit solid angle)
//   [87 + PROBE_GRID^2 + row * PROBE_GRID + column], the hemisphere seen from above: at the
//       direction whose (x, y) is the cell's centre in [-1, 1]^2, the same four in solid-angle
//       measure; all -1 outside the unit disk
#include "GuideDebug/guide_debug.glsl"
#include "common/color.glsl"

layout(local_size_x = 8, local_size_y = 8) in;

layout(binding = 12, std430) writeonly buffer Probe { vec4 p[]; } probe;

const uint PROBE_GRID = 32u;
const uint PROBE_VPLS = 12u;
const uint PROBE_SQUARE = 87u;
const uint PROBE_DISK = PROBE_SQUARE + PROBE_GRID * PROBE_GRID;
const uint PROBE_END = PROBE_DISK + PROBE_GRID * PROBE_GRID;

// The four values of the header comment at a direction; `measure` is 2 pi for square
// densities, 1 for solid-angle ones (brdf cos is per unit solid angle either way).
vec4 densitiesAt(GuidingLobe lobes[GUIDING_LOBES], BrdfParams m, vec3 wo, vec3 wi, float measure) {
  if (!(wi.z > 0.0)) return vec4(0.0);
  vec2 square = hemisphereToSquareEqualArea(wi);
  float lobeDensity = 0.0;
  for (int j = 0; j < GUIDING_LOBES; ++j)
    lobeDensity += lobes[j].weight * gaussianSquarePdf(lobes[j], square) * INV_TWO_PI;
  return vec4(measure * lobeDensity, measure * brdfPdf(m, wo, wi),
              measure * guidedMixturePdf(lobes, m, wo, wi), luminance(brdfEvalCos(m, wo, wi)));
}

void main() {
  uvec2 cell = gl_GlobalInvocationID.xy;
  uint thread = cell.y * PROBE_GRID + cell.x;
  ivec2 pixel = ivec2(pc.probeX, pc.probeY);
  ivec2 size = ivec2(frameData.frameInfo.xy);
  bool inside = all(greaterThanEqual(pixel, ivec2(0))) && all(lessThan(pixel, size));
  vec4 position = inside ? imageLoad(posW, pixel) : vec4(0.0);
  if (!inside || position.w == 0.0) {
    for (uint i = thread; i < PROBE_END; i += PROBE_GRID * PROBE_GRID) probe.p[i] = vec4(0.0);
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
    Vpl record = vpl.v[uint(q.y) * uint(size.x) + uint(q.x)];
    uint flags = floatBitsToUint(record.radianceFlags.w);
    vec4 a = vec4(-1.0, -1.0, luminance(record.radianceFlags.rgb), uintBitsToFloat(flags));
    vec4 b = vec4(0.0), c = vec4(0.0);
    if ((flags & VPL_VALID) != 0u) {
      vec3 direction;
      float pdf = record.positionPdf.w;
      bool usable = true;
      if ((flags & VPL_ESCAPED) != 0u) {
        direction = record.positionPdf.xyz;
      } else {
        vec3 toHit = record.positionPdf.xyz - x;
        usable = dot(toHit, toHit) > 0.0;
        direction = usable ? normalize(toHit) : n;
        if (q != pixel)
          pdf = retargetedPdf(pdf, imageLoad(posW, q).xyz, x, record.positionPdf.xyz,
                              record.normalPdf.xyz);
      }
      vec3 wi = transpose(frame) * direction;
      if (usable && wi.z > 0.0) {
        a.xy = hemisphereToSquareEqualArea(wi);
        float target = luminance(record.radianceFlags.rgb * brdfEvalCos(m, wo, wi));
        b = vec4(pdf > 0.0 ? target / pdf : 0.0, pdf, brdfPdf(m, wo, wi), 0.0);
        c = vec4(wi, 0.0);
      }
    }
    probe.p[PROBE_VPLS + 3u * thread] = a;
    probe.p[PROBE_VPLS + 3u * thread + 1u] = b;
    probe.p[PROBE_VPLS + 3u * thread + 2u] = c;
  }
  if (all(lessThan(cell, uvec2(PROBE_GRID)))) {
    vec2 centre = (vec2(cell) + 0.5) / float(PROBE_GRID);
    probe.p[PROBE_SQUARE + thread] =
        densitiesAt(lobes, m, wo, squareToHemisphereEqualArea(centre), TWO_PI);
    vec2 disk = 2.0 * centre - 1.0;
    float r2 = dot(disk, disk);
    probe.p[PROBE_DISK + thread] =
        r2 < 1.0 ? densitiesAt(lobes, m, wo, vec3(disk, sqrt(1.0 - r2)), 1.0) : vec4(-1.0);
  }
}
