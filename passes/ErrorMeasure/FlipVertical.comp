#version 460
// Second, vertical half of FLIP's separable filters, then the per-pixel error: colour error
// of the filtered colours, feature error of the edge and point responses, combined. LDR-FLIP
// stores it; HDR-FLIP keeps the maximum over exposures.
#include "error_measure.glsl"

layout(local_size_x = 8, local_size_y = 8) in;
layout(binding = 2, REFERENCE_FORMAT) uniform readonly image2D reference;
layout(binding = 3, TEST_FORMAT) uniform readonly image2D test;
METRICS_BUFFER(, 0);
layout(binding = 1, std430) readonly buffer Weights { vec4 values[]; } weights;
FILTERED_BUFFER(readonly, 4);

layout(push_constant) uniform Constants {
  uint width;
  uint height;
  uint hdr;
  uint exposure;
  float cmax;  // powered HyAB distance of green and blue (see flip.glsl)
} pc;

// Y, Cx and Cz: the two Cz Gaussians were filtered apart and are summed here.
vec3 filteredYcc(vec4 sum) { return vec3(sum.xy, sum.z + sum.w); }

// The error of pixel p for one evaluation.
float flipError(ivec2 p) {
  vec4 spatialR = vec4(0.0), spatialT = vec4(0.0);
  for (int k = -SPATIAL_RADIUS; k <= SPATIAL_RADIUS; ++k) {
    uint q = 4u * (uint(clamp(p.y + k, 0, int(pc.height) - 1)) * pc.width + uint(p.x));
    vec4 w = weights.values[k + SPATIAL_RADIUS];
    spatialR += w * filtered.values[q];
    spatialT += w * filtered.values[q + 1u];
  }

  // Rows hold (Gaussian, d/dx, d2/dx2) of x; here y gets the Gaussian for the x derivatives
  // and the derivatives for the x-Gaussian term.
  vec4 edgePointR = vec4(0.0), edgePointT = vec4(0.0);  // (dx, ddx, dy, ddy)
  for (int k = -FEATURE_RADIUS; k <= FEATURE_RADIUS; ++k) {
    uint q = 4u * (uint(clamp(p.y + k, 0, int(pc.height) - 1)) * pc.width + uint(p.x));
    vec3 w = weights.values[2 * SPATIAL_RADIUS + 1 + k + FEATURE_RADIUS].xyz;
    vec3 r = filtered.values[q + 2u].xyz, t = filtered.values[q + 3u].xyz;
    edgePointR += vec4(w.x * r.yz, w.yz * r.x);
    edgePointT += vec4(w.x * t.yz, w.yz * t.x);
  }
  vec2 responseR = vec2(length(edgePointR.xz), length(edgePointR.yw));
  vec2 responseT = vec2(length(edgePointT.xz), length(edgePointT.yw));

  float error = flipCombine(flipColorError(filteredYcc(spatialR), filteredYcc(spatialT), pc.cmax),
                            flipFeatureError(responseR, responseT));
  // A pixel with a NaN or infinite channel in either image is maximally wrong.
  if (!allFinite(imageLoad(reference, p).rgb) || !allFinite(imageLoad(test, p).rgb)) {
    error = 1.0;
  }
  return error;
}

void main() {
  if (pc.hdr != 0u && pc.exposure >= metrics.header.exposureCount) return;
  // A workgroup covers 8 x (8 FLIP_ROWS) pixels, fewer launches as in FlipHorizontal.
  for (int row = 0; row < FLIP_ROWS; ++row) {
    ivec2 p = ivec2(gl_GlobalInvocationID.x,
                    int(gl_WorkGroupID.y) * 8 * FLIP_ROWS + 8 * row + int(gl_LocalInvocationID.y));
    if (p.x >= int(pc.width) || p.y >= int(pc.height)) return;
    float error = flipError(p);
    uint index = 4u * (uint(p.y) * pc.width + uint(p.x));
    if (pc.hdr == 0u) {
      metrics.pixels[index + 2u] = error;
    } else {
      float previous = metrics.pixels[index + 3u];
      metrics.pixels[index + 3u] = pc.exposure == 0u ? error : max(previous, error);
    }
  }
}
