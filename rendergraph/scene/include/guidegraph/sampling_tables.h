// Discrete distributions for shaders: alias tables (Vose 1991) for emissive triangles by
// power and for environment-map texels by luminance x solid angle.
#pragma once

#include <cstdint>
#include <span>
#include <vector>

namespace guidegraph {

// std430-compatible; mirrors AliasEntry in passes/common/scene.glsl. Pick i uniformly, keep it
// with `probability`, else take `alias`. `pdf` is index i's normalised probability.
struct AliasEntry {
  float probability = 1.0f;
  uint32_t alias = 0;
  float pdf = 0.0f;
  uint32_t pad = 0;
};
static_assert(sizeof(AliasEntry) == 16, "AliasEntry must match the std430 GLSL struct");

// Weights that are negative, NaN or Inf count as zero; all-zero weights give a uniform table
// (so a sampler never divides by a zero pdf). An empty input gives one entry of pdf 1.
std::vector<AliasEntry> buildAliasTable(std::span<const float> weights);

// Equirectangular convention (shared with the GLSL): u in [0,1) left to right, v in [0,1) top
// to bottom, theta = v * pi from +Y, phi = u * 2pi - pi, and
//   direction = (sin theta cos phi, cos theta, sin theta sin phi).
// Texels are weighted by luminance x sin(theta) of the texel-centre row, so sampling a texel
// and a point uniformly within it has the solid-angle pdf
//   table[i].pdf * width * height / (2 pi^2 sin theta).
struct EnvironmentDistribution {
  uint32_t width = 0;
  uint32_t height = 0;
  std::vector<AliasEntry> table;  // width * height entries, row-major from the top row
};
EnvironmentDistribution buildEnvironmentDistribution(uint32_t width, uint32_t height,
                                                     std::span<const float> rgb);

}  // namespace guidegraph
