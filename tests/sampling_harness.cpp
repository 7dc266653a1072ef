// The sampling tests' shared statistics and direction-harness helpers (sampling_harness.h).
#include "sampling_harness.h"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <utility>

namespace guidegraph::test {

// Q(a, x) = Gamma(a, x) / Gamma(a): the series for P = 1 - Q below x = a + 1, where it
// converges fast, and the continued fraction for Q (modified Lentz) above.
double regularizedGammaQ(double a, double x) {
  if (!(x > 0.0)) return 1.0;
  const double prefactor = std::exp(a * std::log(x) - x - std::lgamma(a));
  if (x < a + 1.0) {
    double term = 1.0 / a, sum = term;
    for (int n = 1; n < 10000 && term > 1e-17 * sum; ++n) {
      term *= x / (a + n);
      sum += term;
    }
    return std::max(0.0, 1.0 - prefactor * sum);
  }
  constexpr double tiny = 1e-300;
  double b = x + 1.0 - a, c = 1.0 / tiny, d = 1.0 / b, fraction = d;
  for (int i = 1; i < 10000; ++i) {
    const double an = -i * (i - a);
    b += 2.0;
    d = an * d + b;
    if (std::abs(d) < tiny) d = tiny;
    c = b + an / c;
    if (std::abs(c) < tiny) c = tiny;
    d = 1.0 / d;
    const double step = d * c;
    fraction *= step;
    if (std::abs(step - 1.0) < 1e-15) break;
  }
  return prefactor * fraction;
}

double chiSquarePValue(double statistic, int dof) {
  return regularizedGammaQ(0.5 * dof, 0.5 * statistic);
}

std::string describe(const ChiSquare& c) {
  char text[160];
  std::snprintf(text, sizeof text, "chi2 %.1f, %d dof, p %.4f", c.statistic, c.dof, c.pValue);
  return text + (c.detail.empty() ? "" : "; " + c.detail);
}

ChiSquare chiSquareTest(const std::vector<double>& observed, const std::vector<double>& expected,
                        ZeroCells zeroCells) {
  ChiSquare result;
  struct Cell {
    double observed, expected;
    size_t index;
  };
  std::vector<Cell> cells;
  Cell pooled{0.0, 0.0, size_t(-1)};
  for (size_t i = 0; i < observed.size(); ++i) {
    if (zeroCells == ZeroCells::Impossible && expected[i] <= 0.0 && observed[i] > 0.0) {
      result.detail = std::to_string(observed[i]) + " samples in cell " + std::to_string(i) +
                      ", where the pdf is 0";
      return result;
    }
    if (expected[i] < 5.0) {
      pooled.observed += observed[i];
      pooled.expected += expected[i];
    } else {
      cells.push_back({observed[i], expected[i], i});
    }
  }
  if (pooled.expected > 0.0 || pooled.observed > 0.0) {
    if (pooled.expected >= 5.0 || cells.empty()) {
      cells.push_back(pooled);
    } else {
      auto smallest =
          std::min_element(cells.begin(), cells.end(),
                           [](const Cell& a, const Cell& b) { return a.expected < b.expected; });
      smallest->observed += pooled.observed;
      smallest->expected += pooled.expected;
    }
  }
  std::vector<std::pair<double, size_t>> contributions;
  for (const Cell& c : cells) {
    if (c.expected <= 0.0) continue;  // only a pool with nothing to join
    double term = (c.observed - c.expected) * (c.observed - c.expected) / c.expected;
    result.statistic += term;
    contributions.push_back({term, c.index});
  }
  result.dof = int(cells.size()) - 1;
  result.pValue = result.dof > 0 ? chiSquarePValue(result.statistic, result.dof) : 1.0;
  std::sort(contributions.rbegin(), contributions.rend());
  result.detail = "largest terms:";
  for (size_t k = 0; k < std::min<size_t>(4, contributions.size()); ++k) {
    size_t i = contributions[k].second;
    char text[96];
    if (i == size_t(-1)) {
      std::snprintf(text, sizeof text, " pooled %.1f", contributions[k].first);
    } else {
      std::snprintf(text, sizeof text, " cell %zu (%.0f vs %.1f) %.1f", i, observed[i], expected[i],
                    contributions[k].first);
    }
    result.detail += text;
  }
  return result;
}

std::string describe(const Material& m) {
  char text[128];
  std::snprintf(text, sizeof text, "base (%g %g %g) metallic %g roughness %g specular %g", m.r, m.g,
                m.b, m.metallic, m.roughness, m.specular);
  return text;
}

float ggxAlpha(float roughness) {
  return std::max(roughness * roughness, 1e-3f);
}

DirectionConstants directionConstants(Distribution distribution, const Material& m, double thetaO,
                                      Chart chart, uint32_t seed) {
  DirectionConstants c;
  c.baseColorMetallic[0] = m.r;
  c.baseColorMetallic[1] = m.g;
  c.baseColorMetallic[2] = m.b;
  c.baseColorMetallic[3] = m.metallic;
  double theta = thetaO * kPi / 180.0, phi = 0.7;
  c.woRoughness[0] = float(std::sin(theta) * std::cos(phi));
  c.woRoughness[1] = float(std::sin(theta) * std::sin(phi));
  c.woRoughness[2] = float(std::cos(theta));
  c.woRoughness[3] = m.roughness;
  c.specular = m.specular;
  c.distribution = distribution;
  c.chart = chart;
  c.chartAlpha = ggxAlpha(m.roughness);
  c.seed = seed;
  return c;
}

uint32_t chartBin(float a, float phi, uint32_t binsA, uint32_t binsPhi) {
  double u = std::clamp(double(a), 0.0, 1.0);
  double v = std::clamp((double(phi) + kPi) / (2.0 * kPi), 0.0, 1.0);
  uint32_t i = std::min(uint32_t(u * binsA), binsA - 1);
  uint32_t j = std::min(uint32_t(v * binsPhi), binsPhi - 1);
  return j * binsA + i;
}

std::vector<double> expectedChartCounts(const std::vector<float>& density, uint32_t binsA,
                                        uint32_t binsPhi, uint32_t samples) {
  const uint32_t gridX = binsA * kSubdivision, gridY = binsPhi * kSubdivision;
  const uint32_t bins = binsA * binsPhi;
  std::vector<double> expected(bins + 1, 0.0);
  const double cellMass = double(samples) * (1.0 / gridX) * (2.0 * kPi / gridY);
  for (uint32_t y = 0; y < gridY; ++y) {
    for (uint32_t x = 0; x < gridX; ++x) {
      expected[(y / kSubdivision) * binsA + x / kSubdivision] +=
          double(density[size_t(y) * gridX + x]) * cellMass;
    }
  }
  double charted = 0.0;
  for (uint32_t i = 0; i < bins; ++i) charted += expected[i];
  expected[bins] = std::max(0.0, double(samples) - charted);
  return expected;
}

}  // namespace guidegraph::test
