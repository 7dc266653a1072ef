#include "guidegraph/sampling_tables.h"

#include <cmath>
#include <numbers>

#include "guidegraph/error.h"

namespace guidegraph {

std::vector<AliasEntry> buildAliasTable(std::span<const float> weights) {
  size_t n = weights.size();
  if (n == 0) return {AliasEntry{1.0f, 0, 1.0f, 0}};
  std::vector<double> w(n);
  double total = 0.0;
  for (size_t i = 0; i < n; ++i) {
    float x = weights[i];
    w[i] = std::isfinite(x) && x > 0.0f ? double(x) : 0.0;
    total += w[i];
  }
  if (total <= 0.0) {
    std::fill(w.begin(), w.end(), 1.0);
    total = double(n);
  }
  std::vector<AliasEntry> table(n);
  // Scaled probabilities: mean 1; split into entries below and at-or-above the mean.
  std::vector<double> scaled(n);
  std::vector<uint32_t> small, large;
  for (size_t i = 0; i < n; ++i) {
    table[i].pdf = float(w[i] / total);
    scaled[i] = w[i] / total * double(n);
    (scaled[i] < 1.0 ? small : large).push_back(uint32_t(i));
  }
  while (!small.empty() && !large.empty()) {
    uint32_t s = small.back(), l = large.back();
    small.pop_back();
    table[s].probability = float(scaled[s]);
    table[s].alias = l;
    scaled[l] = (scaled[l] + scaled[s]) - 1.0;
    if (scaled[l] < 1.0) {
      large.pop_back();
      small.push_back(l);
    }
  }
  // What is left is 1 up to rounding.
  for (uint32_t i : large) table[i] = {1.0f, i, table[i].pdf, 0};
  for (uint32_t i : small) table[i] = {1.0f, i, table[i].pdf, 0};
  return table;
}

EnvironmentDistribution buildEnvironmentDistribution(uint32_t width, uint32_t height,
                                                     std::span<const float> rgb) {
  if (size_t(width) * height * 3 != rgb.size() || width == 0 || height == 0) {
    throw Error("environment distribution: " + std::to_string(rgb.size()) +
                " values do not make a " + std::to_string(width) + "x" + std::to_string(height) +
                " RGB image");
  }
  std::vector<float> weights(size_t(width) * height);
  for (uint32_t y = 0; y < height; ++y) {
    float sinTheta = std::sin((float(y) + 0.5f) / float(height) * std::numbers::pi_v<float>);
    for (uint32_t x = 0; x < width; ++x) {
      const float* c = &rgb[(size_t(y) * width + x) * 3];
      float luminance = 0.2126f * c[0] + 0.7152f * c[1] + 0.0722f * c[2];
      weights[size_t(y) * width + x] = luminance * sinTheta;
    }
  }
  return {width, height, buildAliasTable(weights)};
}

}  // namespace guidegraph
