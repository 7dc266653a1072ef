#include "graph_test_stats.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <numeric>

namespace guidegraph::cli::stats {
namespace {

// The continued fraction of I_x(a, b) (converges for x < (a + 1) / (a + b + 2)), by the modified
// Lentz method: even and odd terms d_{2m}, d_{2m+1} of the classical expansion.
double betaContinuedFraction(double a, double b, double x) {
  constexpr double kTiny = 1e-300, kEps = 1e-15;
  double c = 1.0, d = 1.0 - (a + b) * x / (a + 1.0);
  if (std::fabs(d) < kTiny) d = kTiny;
  d = 1.0 / d;
  double h = d;
  for (int m = 1; m <= 10000; ++m) {
    double even = m * (b - m) * x / ((a + 2.0 * m - 1.0) * (a + 2.0 * m));
    d = 1.0 + even * d;
    c = 1.0 + even / c;
    d = std::fabs(d) < kTiny ? 1.0 / kTiny : 1.0 / d;
    c = std::fabs(c) < kTiny ? kTiny : c;
    h *= d * c;
    double odd = -(a + m) * (a + b + m) * x / ((a + 2.0 * m) * (a + 2.0 * m + 1.0));
    d = 1.0 + odd * d;
    c = 1.0 + odd / c;
    d = std::fabs(d) < kTiny ? 1.0 / kTiny : 1.0 / d;
    c = std::fabs(c) < kTiny ? kTiny : c;
    double step = d * c;
    h *= step;
    if (std::fabs(step - 1.0) < kEps) break;
  }
  return h;
}

}  // namespace

double incompleteBeta(double a, double b, double x) {
  if (!(a > 0) || !(b > 0) || std::isnan(x)) return std::numeric_limits<double>::quiet_NaN();
  if (x <= 0) return 0.0;
  if (x >= 1) return 1.0;
  double logFront =
      std::lgamma(a + b) - std::lgamma(a) - std::lgamma(b) + a * std::log(x) + b * std::log1p(-x);
  if (x < (a + 1.0) / (a + b + 2.0)) return std::exp(logFront) * betaContinuedFraction(a, b, x) / a;
  return 1.0 - std::exp(logFront) * betaContinuedFraction(b, a, 1.0 - x) / b;
}

double studentTwoSidedP(double t, double df) {
  if (std::isnan(t)) return std::numeric_limits<double>::quiet_NaN();
  if (std::isinf(t)) return 0.0;
  return incompleteBeta(0.5 * df, 0.5, df / (df + t * t));
}

double fisherUpperP(double f, double d1, double d2) {
  if (std::isnan(f)) return std::numeric_limits<double>::quiet_NaN();
  if (f <= 0) return 1.0;
  if (std::isinf(f)) return 0.0;
  return incompleteBeta(0.5 * d2, 0.5 * d1, d2 / (d2 + d1 * f));
}

double normalUpperP(double z) {
  return 0.5 * std::erfc(z / std::sqrt(2.0));
}

double normalUpperQuantile(double p) {
  if (!(p > 0) || !(p < 1)) return std::numeric_limits<double>::quiet_NaN();
  double lo = -40.0, hi = 40.0;  // normalUpperP decreases from 1 to 0 over this range
  for (int i = 0; i < 200 && hi - lo > 1e-15; ++i) {
    double mid = 0.5 * (lo + hi);
    (normalUpperP(mid) > p ? lo : hi) = mid;
  }
  return 0.5 * (lo + hi);
}

Moments moments(const std::vector<double>& values) {
  Moments m;
  m.n = uint32_t(values.size());
  if (values.empty()) return m;
  m.mean = std::accumulate(values.begin(), values.end(), 0.0) / double(values.size());
  double s2 = 0, s4 = 0;
  for (double v : values) {
    double d = (v - m.mean) * (v - m.mean);
    s2 += d;
    s4 += d * d;
  }
  m.variance = values.size() > 1 ? s2 / double(values.size() - 1) : 0.0;
  m.m4 = s4 / double(values.size());
  return m;
}

Welch welch(const Moments& a, const Moments& b) {
  Welch w;
  double ea = a.n > 0 ? a.variance / a.n : 0.0, eb = b.n > 0 ? b.variance / b.n : 0.0;
  double se2 = ea + eb;
  if (!(se2 > 0)) {
    w.p = a.mean == b.mean ? 1.0 : 0.0;
    w.t = a.mean == b.mean ? 0.0 : std::numeric_limits<double>::infinity();
    return w;
  }
  w.t = (a.mean - b.mean) / std::sqrt(se2);
  double denom = (a.n > 1 ? ea * ea / (a.n - 1) : 0.0) + (b.n > 1 ? eb * eb / (b.n - 1) : 0.0);
  w.df = denom > 0 ? se2 * se2 / denom : 1.0;
  w.p = studentTwoSidedP(w.t, w.df);
  return w;
}

std::vector<double> holmAdjust(const std::vector<double>& p) {
  const size_t m = p.size();
  std::vector<size_t> order(m);
  std::iota(order.begin(), order.end(), size_t(0));
  std::stable_sort(order.begin(), order.end(), [&](size_t i, size_t j) { return p[i] < p[j]; });
  std::vector<double> adjusted(m);
  double running = 0.0;
  for (size_t k = 0; k < m; ++k) {
    double value = std::min(1.0, double(m - k) * p[order[k]]);
    running = std::max(running, value);
    adjusted[order[k]] = running;
  }
  return adjusted;
}

double varianceFTestP(const Moments& test, const Moments& golden, double ratio) {
  if (test.n < 2 || golden.n < 2) return 1.0;
  if (!(golden.variance > 0)) return test.variance > 0 ? 0.0 : 1.0;
  return fisherUpperP(test.variance / (ratio * golden.variance), test.n - 1.0, golden.n - 1.0);
}

PooledRatio pooledVarianceRatio(const std::vector<Moments>& test,
                                const std::vector<Moments>& golden, double bound, double alpha) {
  PooledRatio r;
  std::vector<size_t> used;
  double kurtosisSum = 0;
  for (size_t b = 0; b < test.size() && b < golden.size(); ++b) {
    const Moments &t = test[b], &g = golden[b];
    if (t.n < 4 || g.n < 4 || !(t.variance > 0) || !(g.variance > 0)) continue;
    used.push_back(b);
    // m4 / (biased variance)^2 - 3, per sample.
    auto excess = [](const Moments& m) {
      double biased = m.variance * (m.n - 1.0) / m.n;
      return m.m4 / (biased * biased) - 3.0;
    };
    kurtosisSum += 0.5 * (excess(t) + excess(g));
  }
  r.blocks = used.size();
  if (used.empty()) return r;
  r.kurtosis = std::max(0.0, kurtosisSum / double(used.size()));
  double sum = 0, varianceSum = 0;
  for (size_t b : used) {
    const Moments &t = test[b], &g = golden[b];
    // Var(s^2) / sigma^4 ~ 2 / (n - 1) + kurtosis / n; E[log s^2] ~ log sigma^2 - that / 2.
    double vt = 2.0 / (t.n - 1.0) + r.kurtosis / t.n, vg = 2.0 / (g.n - 1.0) + r.kurtosis / g.n;
    sum += std::log(t.variance / g.variance) + 0.5 * vt - 0.5 * vg;
    varianceSum += vt + vg;
  }
  double n = double(used.size());
  double mean = sum / n, se = std::sqrt(varianceSum) / n;
  double z = normalUpperQuantile(0.5 * alpha);
  r.ratio = std::exp(mean);
  r.low = std::exp(mean - z * se);
  r.high = std::exp(mean + z * se);
  r.p = normalUpperP((mean - std::log(bound)) / se);
  return r;
}

}  // namespace guidegraph::cli::stats
