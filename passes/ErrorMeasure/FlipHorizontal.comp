#version 460
// First, horizontal half of FLIP's separable filters for one evaluation (LDR, or one HDR
// exposure): each row tile is converted to YCxCz once into shared memory, then filtered with
// the CSF filters (Y, Cx, and the two Gaussians of Cz kept apart) and the feature filters
// (Gaussian, first and second derivative of the normalised luminance).
// SPATIAL_RADIUS and FEATURE_RADIUS come from the pixels per degree.
#include "error_measure.glsl"

#define TILE 64
#define RADIUS (SPATIAL_RADIUS > FEATURE_RADIUS ? SPATIAL_RADIUS : FEATURE_RADIUS)

layout(local_size_x = TILE) in;
layout(binding = 2, REFERENCE_FORMAT) uniform readonly image2D reference;
layout(binding = 3, TEST_FORMAT) uniform readonly image2D test;
METRICS_BUFFER(readonly, 0);
// Spatial weights (Y, Cx, Cz1, Cz2) for 2 SPATIAL_RADIUS + 1 taps, then feature weights
// (Gaussian, first derivative, second derivative, 0) for 2 FEATURE_RADIUS + 1 taps.
layout(binding = 1, std430) readonly buffer Weights { vec4 values[]; } weights;
FILTERED_BUFFER(writeonly, 4);

layout(push_constant) uniform Constants {
  uint width;
  uint height;
  uint hdr;       // 0: LDR-FLIP; 1: HDR-FLIP at `exposure`
  uint exposure;  // index into the range set by ErrorMeasureSelect
} pc;

shared vec3 referenceRow[TILE + 2 * RADIUS];
shared vec3 testRow[TILE + 2 * RADIUS];

void main() {
  // Uniform per dispatch: exposures past the range's count do nothing.
  if (pc.hdr != 0u && pc.exposure >= metrics.header.exposureCount) return;
  float scale = 1.0;
  if (pc.hdr != 0u) {
    scale = exp2(metrics.header.startExposure + float(pc.exposure) * metrics.header.exposureStep);
  }
  int x = int(gl_GlobalInvocationID.x);
  int x0 = int(gl_WorkGroupID.x) * TILE - RADIUS;
  int center = int(gl_LocalInvocationID.x) + RADIUS;

  // A workgroup walks FLIP_ROWS rows: fewer, longer workgroups cost less to launch, which
  // matters most for the exposures that return at once.
  for (int row = 0; row < FLIP_ROWS; ++row) {
    int y = int(gl_WorkGroupID.y) * FLIP_ROWS + row;
    if (y >= int(pc.height)) break;  // uniform across the workgroup
    barrier();  // the previous row's taps are read
    for (int i = int(gl_LocalInvocationID.x); i < TILE + 2 * RADIUS; i += TILE) {
      ivec2 q = ivec2(clamp(x0 + i, 0, int(pc.width) - 1), y);  // clamp to edge, as the reference
      vec3 r = finiteOrZero(imageLoad(reference, q).rgb);
      vec3 t = finiteOrZero(imageLoad(test, q).rgb);
      referenceRow[i] = linearRgbToYCxCz(flipLdrColor(r, pc.hdr != 0u, scale));
      testRow[i] = linearRgbToYCxCz(flipLdrColor(t, pc.hdr != 0u, scale));
    }
    barrier();
    if (x >= int(pc.width)) continue;

    vec4 spatialR = vec4(0.0), spatialT = vec4(0.0);
    for (int k = -SPATIAL_RADIUS; k <= SPATIAL_RADIUS; ++k) {
      vec4 w = weights.values[k + SPATIAL_RADIUS];
      spatialR += w * referenceRow[center + k].xyzz;
      spatialT += w * testRow[center + k].xyzz;
    }
    vec3 featureR = vec3(0.0), featureT = vec3(0.0);
    for (int k = -FEATURE_RADIUS; k <= FEATURE_RADIUS; ++k) {
      vec3 w = weights.values[2 * SPATIAL_RADIUS + 1 + k + FEATURE_RADIUS].xyz;
      featureR += w * flipFeatureSignal(referenceRow[center + k]);
      featureT += w * flipFeatureSignal(testRow[center + k]);
    }

    uint i = 4u * (uint(y) * pc.width + uint(x));
    filtered.values[i + 0u] = spatialR;
    filtered.values[i + 1u] = spatialT;
    filtered.values[i + 2u] = vec4(featureR, 0.0);
    filtered.values[i + 3u] = vec4(featureT, 0.0);
  }
}
