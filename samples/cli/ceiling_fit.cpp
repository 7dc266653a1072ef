#include "ceiling_fit.h"

#include <algorithm>
#include <array>
#include <cmath>
#include <limits>

namespace guidegraph::cli::ceiling {
namespace {

// A density below this (per unit solid angle) is taken as this, so a sample the model can
// hardly produce gives a huge but finite second moment.
constexpr double kMinPdf = 1e-12;

bool finite(double v) {
  return std::isfinite(v);
}

double positive(float v) {
  return std::isfinite(v) && v > 0.0f ? double(v) : 0.0;
}
double value(const Sample& s) {
  return positive(s.f);
}
double emission(const Sample& s) {
  return positive(s.e);
}
double brdfOf(const Sample& s) {
  return positive(s.b);
}
double clamp01(double v) {
  return finite(v) ? std::clamp(v, 0.0, 1.0) : 0.5;
}

// The power heuristic's weight of a strategy with density a against one with density b, as
// sampling.glsl's powerHeuristic: 0 when a cannot sample, 1 when b cannot.
double power(double a, double b) {
  if (!(a > 0.0)) return 0.0;
  if (!(b > 0.0) || !finite(b)) return finite(a) ? 1.0 : 0.5;
  double m = std::max(a, b);
  a /= m;
  b /= m;
  return a * a / (a * a + b * b);
}

// The first bounce's integrand under a strategy of density p: the part no MIS weight touches
// plus the first segment's emission weighted against light sampling.
double integrandAt(const Sample& s, double p) {
  return value(s) + emission(s) * power(p, positive(s.l));
}

// The next-event sample's contribution under a first-bounce density p at its direction.
double nextEventAt(const Sample& s, double p) {
  double g = positive(s.g);
  if (g == 0.0) return 0.0;
  return g * (s.gl < 0.0f ? 1.0 : power(positive(s.gl), p));
}

// What the EM fits and the histogram are fitted to: the whole first-bounce integrand with its
// emission unweighted (the paper's target, Li f cos), or weighted as BRDF sampling weighs it.
double fitTarget(const Sample& s, bool brdfWeighted) {
  return brdfWeighted ? integrandAt(s, brdfOf(s)) : value(s) + emission(s);
}

// A sample that carries weight: its square point, the target, target / q, the BRDF pdf, and
// the sample (for the MIS-weighted integrand).
struct Point {
  double x, y, f, w, b;
  const Sample* sample;
};

std::vector<Point> weightedPoints(std::span<const Sample> samples, bool brdfWeighted = false) {
  std::vector<Point> points;
  for (const Sample& s : samples) {
    double f = fitTarget(s, brdfWeighted);
    if (f > 0.0 && finite(f))
      points.push_back({clamp01(s.u), clamp01(s.v), f, f / kUniformPdf, brdfOf(s), &s});
  }
  return points;
}

// The lobe from weighted means and second moments, regularised as guiding.glsl does.
Lobe lobeFrom(double ex, double ey, double exx, double eyy, double exy, double weight) {
  Lobe l;
  l.meanX = clamp01(ex);
  l.meanY = clamp01(ey);
  l.xx = std::max(exx - l.meanX * l.meanX, 0.0) + kMinVariance;
  l.yy = std::max(eyy - l.meanY * l.meanY, 0.0) + kMinVariance;
  double limit = 0.99 * std::sqrt(l.xx * l.yy);
  l.xy = std::clamp(exy - l.meanX * l.meanY, -limit, limit);
  l.weight = weight;
  return l;
}

void clampTotalWeight(Model& model) {
  if (model.lobes.empty()) return;
  double total = model.gaussianWeight();
  if (!(total > 0.0)) {
    for (Lobe& l : model.lobes) l.weight = kMinWeight / double(model.lobes.size());
  } else if (total < kMinWeight || total > kMaxWeight) {
    double scale = std::clamp(total, kMinWeight, kMaxWeight) / total;
    for (Lobe& l : model.lobes) l.weight *= scale;
  }
}

// The model's solid-angle density at square point (x, y) where the BRDF's is b.
double densityAt(const Model& model, double x, double y, double b) {
  if (model.cells > 0 && model.histogram.size() == size_t(model.cells) * size_t(model.cells)) {
    int cells = model.cells;
    int cx = std::min(int(x * cells), cells - 1), cy = std::min(int(y * cells), cells - 1);
    return model.histogramWeight * model.histogram[size_t(cy) * size_t(cells) + size_t(cx)] *
               kUniformPdf +
           (1.0 - model.histogramWeight) * b;
  }
  double p = (1.0 - model.gaussianWeight()) * b;
  for (const Lobe& l : model.lobes) p += l.weight * gaussianSquarePdf(l, x, y) * kUniformPdf;
  return p;
}

double pointPdf(const Model& model, const Point& p) {
  return densityAt(model, p.x, p.y, p.b);
}

// One E-step under `model` and an M-step with per-point weights `w` (already scaled to at most
// 1). A lobe no point falls on keeps its shape with pi = 0.
void emStep(const std::vector<Point>& points, const std::vector<double>& w, Model& model) {
  size_t k = model.lobes.size();
  std::vector<double> g(k), sum(k, 0.0), sx(k, 0.0), sy(k, 0.0), sxx(k, 0.0), syy(k, 0.0),
      sxy(k, 0.0);
  double total = 0.0, brdfShare = 1.0 - model.gaussianWeight();
  for (size_t i = 0; i < points.size(); ++i) {
    if (!(w[i] > 0.0)) continue;
    const Point& p = points[i];
    total += w[i];
    double mixture = brdfShare * p.b;
    for (size_t j = 0; j < k; ++j) {
      g[j] = model.lobes[j].weight * gaussianSquarePdf(model.lobes[j], p.x, p.y) * kUniformPdf;
      mixture += g[j];
    }
    if (!(mixture > 0.0) || !finite(mixture)) continue;
    for (size_t j = 0; j < k; ++j) {
      double r = w[i] * g[j] / mixture;
      sum[j] += r;
      sx[j] += r * p.x;
      sy[j] += r * p.y;
      sxx[j] += r * p.x * p.x;
      syy[j] += r * p.y * p.y;
      sxy[j] += r * p.x * p.y;
    }
  }
  if (!(total > 0.0)) return;
  for (size_t j = 0; j < k; ++j) {
    if (sum[j] > 0.0 && finite(sum[j])) {
      model.lobes[j] = lobeFrom(sx[j] / sum[j], sy[j] / sum[j], sxx[j] / sum[j], syy[j] / sum[j],
                                sxy[j] / sum[j], sum[j] / total);
    } else {
      model.lobes[j].weight = 0.0;
    }
  }
  clampTotalWeight(model);
}

// Weights f / q scaled by their largest, so any radiance trains alike.
std::vector<double> scaledWeights(const std::vector<Point>& points) {
  double largest = 0.0;
  for (const Point& p : points) largest = std::max(largest, p.w);
  std::vector<double> w(points.size(), 0.0);
  if (!(largest > 0.0) || !finite(largest)) return w;
  for (size_t i = 0; i < points.size(); ++i) w[i] = points[i].w / largest;
  return w;
}

// Weighted moments of the points (all with one weight per point) as one lobe.
Lobe momentsLobe(const std::vector<Point>& points, const std::vector<double>& w,
                 const std::vector<int>* cluster, int which, double* weightSum) {
  double s = 0, sx = 0, sy = 0, sxx = 0, syy = 0, sxy = 0;
  for (size_t i = 0; i < points.size(); ++i) {
    if (cluster && (*cluster)[i] != which) continue;
    const Point& p = points[i];
    s += w[i];
    sx += w[i] * p.x;
    sy += w[i] * p.y;
    sxx += w[i] * p.x * p.x;
    syy += w[i] * p.y * p.y;
    sxy += w[i] * p.x * p.y;
  }
  *weightSum = s;
  if (!(s > 0.0)) return lobeFrom(0.5, 0.5, 0.25 + 0.01, 0.25 + 0.01, 0.25, 0.0);
  return lobeFrom(sx / s, sy / s, sxx / s, syy / s, sxy / s, 0.0);
}

// Sums over samples from which the variance of the first-hit estimator (next-event sample
// plus first bounce, MIS-weighted) under a density follows.
struct Sums {
  double n = 0, x = 0, xx = 0, m = 0, y = 0, yy = 0;
  void add(const Sample& s, double p, double pAtLight) {
    n += 1.0;
    double f = integrandAt(s, p), x1 = f / kUniformPdf;
    x += x1;
    xx += x1 * x1;
    if (f > 0.0) m += x1 * f / std::max(p, kMinPdf);
    double y1 = nextEventAt(s, pAtLight);
    y += y1;
    yy += y1 * y1;
  }
  // V = E_q[f^2 / (p q)] - I^2 (I^2 as the mean of x_i x_j, i != j) plus the next-event
  // sample's variance.
  double variance() const {
    if (n < 2.0) return 0.0;
    double integralSquared = (x * x - xx) / (n * (n - 1.0));
    double bounce = m / n - integralSquared;
    double nextEvent = (yy - y * y / n) / (n - 1.0);
    return bounce + std::max(nextEvent, 0.0);
  }
};

// Sets the lobe's pi in [kMinWeight, kMaxWeight] to the minimum of the samples' first-hit
// variance (a grid, then golden-section search around its best) and returns that minimum.
double optimiseWeight(std::span<const Sample> samples, Lobe& lobe) {
  std::vector<double> g(samples.size()), gl(samples.size());
  for (size_t i = 0; i < samples.size(); ++i) {
    g[i] = gaussianSquarePdf(lobe, clamp01(samples[i].u), clamp01(samples[i].v)) * kUniformPdf;
    gl[i] =
        positive(samples[i].g) > 0.0
            ? gaussianSquarePdf(lobe, clamp01(samples[i].nu), clamp01(samples[i].nv)) * kUniformPdf
            : 0.0;
  }
  auto moment = [&](double pi) {
    Sums sums;
    for (size_t i = 0; i < samples.size(); ++i) {
      const Sample& s = samples[i];
      sums.add(s, pi * g[i] + (1.0 - pi) * brdfOf(s), pi * gl[i] + (1.0 - pi) * positive(s.nb));
    }
    return sums.variance();
  };
  // Convex in pi without MIS; with it, a coarse grid first keeps the search off a poor local
  // minimum.
  double gridBest = kMinWeight, gridMoment = moment(kMinWeight);
  const int grid = 10;
  for (int k = 1; k <= grid; ++k) {
    double pi = kMinWeight + (kMaxWeight - kMinWeight) * k / grid;
    double m = moment(pi);
    if (m < gridMoment) {
      gridMoment = m;
      gridBest = pi;
    }
  }
  const double step = (kMaxWeight - kMinWeight) / grid;
  const double phi = 0.5 * (std::sqrt(5.0) - 1.0);
  double a = std::max(kMinWeight, gridBest - step), b = std::min(kMaxWeight, gridBest + step);
  double c = b - phi * (b - a), d = a + phi * (b - a);
  double mc = moment(c), md = moment(d);
  for (int i = 0; i < 20; ++i) {
    if (mc < md) {
      b = d;
      d = c;
      md = mc;
      c = b - phi * (b - a);
      mc = moment(c);
    } else {
      a = c;
      c = d;
      mc = md;
      d = a + phi * (b - a);
      md = moment(d);
    }
  }
  double best = 0.5 * (a + b), bestMoment = moment(best);
  if (gridMoment < bestMoment) {
    best = gridBest;
    bestMoment = gridMoment;
  }
  lobe.weight = best;
  return bestMoment;
}

}  // namespace

double Model::gaussianWeight() const {
  double total = 0.0;
  for (const Lobe& l : lobes) total += l.weight;
  return total;
}

double Model::pdf(const Sample& s) const {
  return densityAt(*this, clamp01(s.u), clamp01(s.v), brdfOf(s));
}

double gaussianSquarePdf(const Lobe& lobe, double x, double y) {
  double det = lobe.xx * lobe.yy - lobe.xy * lobe.xy;
  if (!(det > 0.0) || !finite(det)) return 0.0;
  double dx = x - lobe.meanX, dy = y - lobe.meanY;
  double q = (lobe.yy * dx * dx - 2.0 * lobe.xy * dx * dy + lobe.xx * dy * dy) / det;
  double v = std::exp(-0.5 * q) / (2.0 * kPi * std::sqrt(det));
  return finite(v) ? v : 0.0;
}

Lobe lobeFromMoments(const float moments[4], float momentXY, float weight) {
  Lobe l = lobeFrom(moments[0], moments[1], moments[2], moments[3], momentXY, 0.0);
  l.weight = finite(weight) ? std::clamp(double(weight), 0.0, 1.0) : 0.0;
  return l;
}

Model fitEm(std::span<const Sample> samples, int lobes, int iterations, bool brdfWeighted) {
  Model model;
  std::vector<Point> points = weightedPoints(samples, brdfWeighted);
  std::vector<double> w = scaledWeights(points);
  if (points.empty() || lobes < 1 || !(*std::max_element(w.begin(), w.end()) > 0.0)) return model;
  double total = 0.0;
  if (lobes == 1) {
    model.lobes.push_back(momentsLobe(points, w, nullptr, 0, &total));
    model.lobes[0].weight = 0.5;
  } else {
    // Centres: the heaviest point, then each next the point with the largest weight times
    // squared distance to the nearest centre so far (k-means++ without the dice).
    std::vector<size_t> centres{size_t(std::max_element(w.begin(), w.end()) - w.begin())};
    std::vector<double> nearest(points.size(), std::numeric_limits<double>::max());
    while (int(centres.size()) < lobes) {
      const Point& c = points[centres.back()];
      size_t pick = 0;
      double pickScore = 0.0;
      for (size_t i = 0; i < points.size(); ++i) {
        double dx = points[i].x - c.x, dy = points[i].y - c.y;
        nearest[i] = std::min(nearest[i], dx * dx + dy * dy);
        double score = w[i] * nearest[i];
        if (score > pickScore) {
          pickScore = score;
          pick = i;
        }
      }
      if (!(pickScore > 0.0)) break;  // every point sits on a centre: fewer lobes suffice
      centres.push_back(pick);
    }
    std::vector<int> cluster(points.size(), 0);
    for (size_t i = 0; i < points.size(); ++i) {
      double best = std::numeric_limits<double>::max();
      for (size_t j = 0; j < centres.size(); ++j) {
        double dx = points[i].x - points[centres[j]].x, dy = points[i].y - points[centres[j]].y;
        if (dx * dx + dy * dy < best) {
          best = dx * dx + dy * dy;
          cluster[i] = int(j);
        }
      }
    }
    double all = 0.0;
    for (double v : w) all += v;
    for (size_t j = 0; j < centres.size(); ++j) {
      double s = 0.0;
      Lobe l = momentsLobe(points, w, &cluster, int(j), &s);
      l.weight = all > 0.0 ? 0.5 * s / all : 0.0;
      model.lobes.push_back(l);
    }
  }
  clampTotalWeight(model);
  for (int it = 0; it < iterations; ++it) {
    Model previous = model;
    emStep(points, w, model);
    double change = 0.0;
    for (size_t j = 0; j < model.lobes.size(); ++j) {
      const Lobe &a = model.lobes[j], &b = previous.lobes[j];
      change = std::max({change, std::abs(a.meanX - b.meanX), std::abs(a.meanY - b.meanY),
                         std::abs(a.xx - b.xx), std::abs(a.yy - b.yy), std::abs(a.xy - b.xy),
                         std::abs(a.weight - b.weight)});
    }
    if (!(change > 1e-4)) break;
  }
  return model;
}

Model fitLowVariance(std::span<const Sample> samples) {
  return fitLowVariance(samples, fitEm(samples, 1));
}

Model fitLowVariance(std::span<const Sample> samples, const Model& start) {
  Model best = start;
  // Also from the integrand as BRDF sampling weighs its emission (what MIS leaves to it).
  Model weighted = fitEm(samples, 1, 50, true);
  if (best.lobes.empty()) best = weighted;
  if (best.lobes.empty()) return best;
  std::vector<Point> points = weightedPoints(samples);
  double bestMoment = optimiseWeight(samples, best.lobes[0]);
  if (!weighted.lobes.empty()) {
    double moment = optimiseWeight(samples, weighted.lobes[0]);
    if (moment < bestMoment) {
      bestMoment = moment;
      best = weighted;
    }
  }
  // Chi-square EM: the M-step weighs each sample by its estimator value f / p as well (f with
  // the current density's MIS weight), which moves the lobe toward what it undersamples.
  Model current = best;
  for (int it = 0; it < 10; ++it) {
    std::vector<double> w(points.size(), 0.0);
    double largest = 0.0;
    for (size_t i = 0; i < points.size(); ++i) {
      double p = std::max(pointPdf(current, points[i]), kMinPdf);
      double f = integrandAt(*points[i].sample, p);
      w[i] = f * f / (kUniformPdf * p);
      largest = std::max(largest, finite(w[i]) ? w[i] : 0.0);
    }
    if (!(largest > 0.0) || !finite(largest)) break;
    for (double& v : w) v = finite(v) ? v / largest : 0.0;
    emStep(points, w, current);
    double moment = optimiseWeight(samples, current.lobes[0]);
    if (moment < bestMoment) {
      bestMoment = moment;
      best = current;
    }
  }
  // Wider or narrower than any fixed point of the two EMs.
  Model base = best;
  for (double scale : {0.5, 0.7071, 1.4142, 2.0, 2.8284, 4.0}) {
    Model candidate = base;
    Lobe& l = candidate.lobes[0];
    l.xx = std::max(l.xx * scale, kMinVariance);
    l.yy = std::max(l.yy * scale, kMinVariance);
    double limit = 0.99 * std::sqrt(l.xx * l.yy);
    l.xy = std::clamp(l.xy * scale, -limit, limit);
    double moment = optimiseWeight(samples, l);
    if (moment < bestMoment) {
      bestMoment = moment;
      best = candidate;
    }
  }
  return best;
}

Model fitHistogram(std::span<const Sample> samples, int cells, double weight) {
  Model model;
  if (cells < 1) return model;
  std::vector<double> sums(size_t(cells) * size_t(cells), 0.0);
  double total = 0.0;
  for (const Point& p : weightedPoints(samples)) {
    int cx = std::min(int(p.x * cells), cells - 1), cy = std::min(int(p.y * cells), cells - 1);
    sums[size_t(cy) * size_t(cells) + size_t(cx)] += p.w;
    total += p.w;
  }
  if (!(total > 0.0) || !finite(total)) return model;
  for (double& s : sums) s *= double(cells) * double(cells) / total;
  model.cells = cells;
  model.histogram = std::move(sums);
  model.histogramWeight = std::clamp(weight, 0.0, 1.0);
  return model;
}

double firstHitVariance(std::span<const Sample> samples, const Model& model) {
  Sums sums;
  for (const Sample& s : samples) {
    double p = model.pdf(s);
    double pAtLight =
        positive(s.g) > 0.0 ? densityAt(model, clamp01(s.nu), clamp01(s.nv), positive(s.nb)) : 0.0;
    sums.add(s, p, pAtLight);
  }
  double v = sums.variance();
  return finite(v) ? std::max(v, 0.0) : std::numeric_limits<double>::infinity();
}

std::vector<std::string> ceilingModelNames(int window) {
  std::vector<std::string> names{"brdf", "lobe1-em", "lobe1-var", "lobe2-em", "lobe4-em", "hist8"};
  if (window > 1) {
    std::string suffix = "/" + std::to_string(window) + "x" + std::to_string(window);
    for (size_t m = 1; m < kPerPixelModels; ++m) names.push_back(names[m] + suffix);
  }
  return names;
}

Vec3 squareToHemisphere(double u, double v) {
  double ox = 2.0 * u - 1.0, oy = 2.0 * v - 1.0;
  double dx = 0.0, dy = 0.0;
  if (ox != 0.0 || oy != 0.0) {
    double r, theta;
    if (std::abs(ox) > std::abs(oy)) {
      r = ox;
      theta = 0.25 * kPi * (oy / ox);
    } else {
      r = oy;
      theta = 0.5 * kPi - 0.25 * kPi * (ox / oy);
    }
    dx = r * std::cos(theta);
    dy = r * std::sin(theta);
  }
  double r2 = std::min(dx * dx + dy * dy, 1.0);
  double scale = std::sqrt(2.0 - r2);
  return {dx * scale, dy * scale, 1.0 - r2};
}

void hemisphereToSquare(const Vec3& w, double& u, double& v) {
  double z = std::clamp(w.z, 0.0, 1.0);
  double dx = w.x / std::sqrt(1.0 + z), dy = w.y / std::sqrt(1.0 + z);
  double r = std::sqrt(dx * dx + dy * dy);
  if (r == 0.0) {
    u = v = 0.5;
    return;
  }
  double phi = std::atan2(dy, dx);
  const double q = 0.25 * kPi;
  if (phi < -q) phi += 2.0 * kPi;
  double ox, oy;
  if (phi < q) {
    ox = r;
    oy = r * phi / q;
  } else if (phi < 3.0 * q) {
    ox = r * (0.5 * kPi - phi) / q;
    oy = r;
  } else if (phi < 5.0 * q) {
    ox = -r;
    oy = -r * (phi - kPi) / q;
  } else {
    ox = -r * (1.5 * kPi - phi) / q;
    oy = -r;
  }
  u = std::clamp(0.5 * ox + 0.5, 0.0, 1.0);
  v = std::clamp(0.5 * oy + 0.5, 0.0, 1.0);
}

void orthonormalBasis(const Vec3& n, Vec3& t, Vec3& b) {
  double s = n.z >= 0.0 ? 1.0 : -1.0;
  double a = -1.0 / (s + n.z);
  double c = n.x * n.y * a;
  t = {1.0 + s * n.x * n.x * a, s * c, -s * n.x};
  b = {c, s + n.y * n.y * a, -n.y};
}

PixelResult evaluatePixel(std::span<const Sample> samples, std::span<const Model> online,
                          const std::vector<Sample>* pooled) {
  PixelResult r;
  size_t fitted = ceilingModelNames(pooled ? 5 : 1).size();
  r.variance.assign(fitted + online.size(), 0.0);
  r.inSampleVariance.assign(fitted + online.size(), 0.0);
  size_t n = samples.size() & ~size_t(1);
  if (n < 2) return r;
  samples = samples.first(n);
  double sum = 0.0;
  for (const Sample& s : samples) {
    if (s.f < 0.0f) return r;  // background: no surface to guide
    r.nonZero += fitTarget(s, false) > 0.0;
    // The first hit's integral (next event plus bounce) as BRDF sampling splits it.
    double b = brdfOf(s);
    sum += integrandAt(s, b) / kUniformPdf + nextEventAt(s, positive(s.nb));
  }
  r.integral = sum / double(n);
  if (r.nonZero < kMinNonZero || !(r.integral > 0.0) || !finite(r.integral)) return r;

  std::vector<Sample> even, odd;
  for (size_t i = 0; i < n; ++i) (i % 2 ? odd : even).push_back(samples[i]);
  // Variances scored on the other half (held out) and on the fit half itself.
  std::vector<double>& heldOut = r.variance;
  std::vector<double>& inSample = r.inSampleVariance;
  heldOut[0] = inSample[0] = firstHitVariance(samples, Model{});
  // The five fits of one half: lobe1-em, lobe1-var (from lobe1-em), lobe2-em, lobe4-em, hist8.
  auto fitAll = [](std::span<const Sample> s) {
    std::array<Model, 5> m;
    m[0] = fitEm(s, 1);
    m[1] = fitLowVariance(s, m[0]);
    m[2] = fitEm(s, 2);
    m[3] = fitEm(s, 4);
    m[4] = fitHistogram(s);
    return m;
  };
  // `first`: where the five go; `data` turns a half into the fit's input.
  auto crossValidate = [&](size_t first, auto data) {
    std::array<Model, 5> onEven = fitAll(data(std::span<const Sample>(even)));
    std::array<Model, 5> onOdd = fitAll(data(std::span<const Sample>(odd)));
    for (size_t k = 0; k < 5; ++k) {
      heldOut[first + k] =
          0.5 * (firstHitVariance(odd, onEven[k]) + firstHitVariance(even, onOdd[k]));
      inSample[first + k] =
          0.5 * (firstHitVariance(even, onEven[k]) + firstHitVariance(odd, onOdd[k]));
    }
  };
  crossValidate(1, [](std::span<const Sample> half) {
    return std::vector<Sample>(half.begin(), half.end());
  });
  if (pooled) {
    // The fit half scaled to a unit integral like the neighbours', then the neighbours.
    crossValidate(kPerPixelModels, [&](std::span<const Sample> half) {
      std::vector<Sample> data(half.begin(), half.end());
      scaleToUnitIntegral(data);
      data.insert(data.end(), pooled->begin(), pooled->end());
      return data;
    });
  }
  for (size_t k = 0; k < online.size(); ++k)
    heldOut[fitted + k] = inSample[fitted + k] = firstHitVariance(samples, online[k]);
  for (size_t m = 0; m < heldOut.size(); ++m) {
    if (!finite(heldOut[m]) || !finite(inSample[m])) {
      PixelResult invalid;
      invalid.nonZero = r.nonZero;
      invalid.integral = r.integral;
      invalid.variance.assign(r.variance.size(), 0.0);
      invalid.inSampleVariance.assign(r.variance.size(), 0.0);
      return invalid;
    }
  }
  r.valid = true;
  return r;
}

double firstHitIntegral(std::span<const Sample> samples) {
  if (samples.empty()) return 0.0;
  double sum = 0.0;
  for (const Sample& s : samples) {
    if (s.f < 0.0f) continue;
    sum += integrandAt(s, brdfOf(s)) / kUniformPdf + nextEventAt(s, positive(s.nb));
  }
  return sum / double(samples.size());
}

void scaleToUnitIntegral(std::vector<Sample>& samples) {
  double integral = firstHitIntegral(samples);
  float scale = integral > 0.0 && finite(1.0 / integral) ? float(1.0 / integral) : 0.0f;
  for (Sample& s : samples) {
    s.f = float(value(s)) * scale;
    s.e = float(emission(s)) * scale;
    s.g = float(positive(s.g)) * scale;
  }
}

std::vector<Aggregate> aggregate(std::span<const PixelResult> pixels,
                                 const std::vector<bool>& include, bool inSample) {
  size_t models = 0;
  for (const PixelResult& p : pixels) models = std::max(models, p.variance.size());
  std::vector<Aggregate> out(models);
  for (size_t m = 0; m < models; ++m) {
    double numerator = 0.0, denominator = 0.0;
    std::vector<double> ratios;
    for (size_t i = 0; i < pixels.size(); ++i) {
      const PixelResult& p = pixels[i];
      if (!p.valid || p.variance.size() != models) continue;
      if (!include.empty() && (i >= include.size() || !include[i])) continue;
      bool fitHalf = inSample && p.inSampleVariance.size() == models;
      double model = fitHalf ? p.inSampleVariance[m] : p.variance[m];
      double scale = p.integral * p.integral + kRelEpsilon;
      numerator += p.variance[0] / scale;
      denominator += model / scale;
      // A per-pixel floor keeps a zero-variance estimate finite.
      double floor = 1e-6 * scale;
      ratios.push_back((p.variance[0] + floor) / (model + floor));
    }
    out[m].pixels = int(ratios.size());
    if (ratios.empty()) continue;
    if (denominator > 0.0 && finite(numerator / denominator)) {
      out[m].ratio = numerator / denominator;
    } else if (numerator == 0.0 && denominator == 0.0) {
      out[m].ratio = 1.0;
    }
    std::sort(ratios.begin(), ratios.end());
    size_t k = ratios.size();
    out[m].medianRatio = k % 2 ? ratios[k / 2] : 0.5 * (ratios[k / 2 - 1] + ratios[k / 2]);
  }
  return out;
}

std::optional<double> ceilingFraction(std::optional<double> ratio, std::optional<double> ceiling) {
  if (!ratio || !ceiling || !(*ratio > 0.0) || !(*ceiling > 1.001)) return std::nullopt;
  double v = (1.0 - 1.0 / *ratio) / (1.0 - 1.0 / *ceiling);
  if (!finite(v)) return std::nullopt;
  return v;
}

}  // namespace guidegraph::cli::ceiling
