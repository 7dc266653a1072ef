// The fitting and scoring behind `guidegraph bench-ceiling` (ceiling_bench.cpp), kept free of
// Vulkan so it can be tested on synthetic pixels (tests/ceiling_fit_test.cpp).
//
// A pixel's probe is S frames of its first hit's estimator with the first bounce drawn
// uniformly over the equal-area square of the hemisphere (solid-angle density q = 1 / (2 pi)):
// per frame the bounce's integrand in two parts (f, what no first-bounce MIS weight touches;
// e, the first segment's emission with its light-sampling pdf l), the BRDF's pdf b there, and
// the next-event sample (its unweighted value g, light pdf and direction). A first-bounce
// density p has, as the one-sample estimator of the first hit, with f_p = f + e w(p, l) and the
// next-event value g w(l', p) (power heuristic w, as the trace weighs them):
//   V(p) = E_q[f_p^2 / (p q)] - (E_q[f_p / q])^2 + Var[g w(l', p)],
// estimated from the same samples: the variance of the pixel given its first hit. Gaussians are
// not truncated to the square: the mass outside it is the null samples the trace makes.
#pragma once

#include <optional>
#include <span>
#include <string>
#include <vector>

namespace guidegraph::cli::ceiling {

inline constexpr double kPi = 3.14159265358979323846;
inline constexpr double kUniformPdf = 1.0 / (2.0 * kPi);  // q, per unit solid angle
// As passes/common/guiding.glsl: the variance added to every lobe, pi's range.
inline constexpr double kMinVariance = 1e-4;
inline constexpr double kMinWeight = 0.02;
inline constexpr double kMaxWeight = 0.95;
// A pixel with fewer non-zero bounce samples (f + e > 0) than this is not scored.
inline constexpr int kMinNonZero = 16;
// relMSE's epsilon: pixels weigh V / (I^2 + kRelEpsilon).
inline constexpr double kRelEpsilon = 1e-2;

struct Sample {
  float u = 0, v = 0;  // the bounce direction's point in the unit square
  float f = 0;  // what reaches x beyond the first segment's emission (brdf cos Li); < 0: background
  float b = 0;  // the BRDF's solid-angle pdf of the direction
  float e = 0;  // the first segment's emission, unweighted (brdf cos Le)
  float l = 0;  // light sampling's pdf of that emission (0: not light-sampled, MIS weight 1)
  float nu = 0.5f, nv = 0.5f;  // the next-event sample's direction in the square
  float g = 0;                 // its unweighted value brdf cos Le / pdf (0: none, occluded)
  float gl = 0;                // its light pdf (< 0: a delta light, MIS weight 1)
  float nb = 0;                // the BRDF's pdf in its direction
};

// One Gaussian over the square with its mixing weight pi.
struct Lobe {
  double meanX = 0.5, meanY = 0.5;
  double xx = 1.0, xy = 0.0, yy = 1.0;  // covariance
  double weight = 0.0;
};

// A first-bounce density per unit solid angle: the lobes' sum of pi_j N_j / (2 pi), or a
// piecewise-constant histogram's histogramWeight h / (2 pi), plus the BRDF with what is left.
// The empty model is the BRDF alone.
struct Model {
  std::vector<Lobe> lobes;
  int cells = 0;                  // histogram: cells x cells over the square, rows along v
  std::vector<double> histogram;  // density per unit square area, integrates to 1
  double histogramWeight = 0.0;
  double pdf(const Sample& s) const;
  double gaussianWeight() const;  // sum of the lobes' pi
};

// The density of a lobe's Gaussian per unit square area at (x, y); 0 for a degenerate one.
double gaussianSquarePdf(const Lobe& lobe, double x, double y);
// guiding.glsl's lobeFromMoments: the mean clamped to the square, 1e-4 added to each variance,
// |correlation| <= 0.99, pi clamped to [0, 1].
Lobe lobeFromMoments(const float moments[4], float momentXY, float weight);

// Weighted-likelihood EM of `lobes` Gaussians beside the BRDF (weights (f + e) / q, the
// integrand with its emission unweighted, or with `brdfWeighted` weighted as BRDF sampling
// weighs it; E-step posteriors of each lobe against the BRDF), the total pi kept in
// [0.02, 0.95]. K = 1 starts from the weighted moments, K > 1 from centres on the heaviest
// samples (k-means++-like, deterministic). No usable sample: the BRDF alone.
Model fitEm(std::span<const Sample> samples, int lobes, int iterations = 50,
            bool brdfWeighted = false);
// One Gaussian beside the BRDF chosen for a low first-hit variance V on `samples`: from
// fitEm(1) (both targets), by chi-square EM steps (weights (f_p / q) (f_p / p)), pi searched on
// [0.02, 0.95] and the covariance scaled by 0.5..4; the lowest V wins.
Model fitLowVariance(std::span<const Sample> samples);
Model fitLowVariance(std::span<const Sample> samples, const Model& start);  // from this fitEm(1)
// cells x cells piecewise-constant density proportional to the per-cell sum of (f + e) / q, mixed
// `weight` : 1 - weight with the BRDF (defensive).
Model fitHistogram(std::span<const Sample> samples, int cells = 8, double weight = 0.9);

// V of the model's density over `samples` (non-finite values count as 0), >= 0.
double firstHitVariance(std::span<const Sample> samples, const Model& model);
// The first hit's integral estimated from the samples (BRDF sampling's split; any density's
// has the same expectation), and the samples' f, e, g scaled so that it is 1 (0 if it is 0).
double firstHitIntegral(std::span<const Sample> samples);
void scaleToUnitIntegral(std::vector<Sample>& samples);

// The fitted models, in this order: the BRDF, five fitted to the pixel's own samples and, with
// a fit window over 1, the same five fitted with the neighbours' samples pooled in
// ("lobe1-em/5x5", ...). evaluatePixel appends the online models after them.
std::vector<std::string> ceilingModelNames(int window = 1);
inline constexpr size_t kPerPixelModels = 6;  // brdf and the five per-pixel fits

struct PixelResult {
  bool valid = false;  // enough non-zero samples and I > 0
  int nonZero = 0;
  double integral = 0.0;         // I, the first hit's integral (next event and bounce)
  std::vector<double> variance;  // per model (ceilingModelNames, then online), >= 0
  // The same, each fitted model scored on the half it was fitted to: optimistic (below what
  // the model family can reach, in expectation) where `variance` is pessimistic.
  std::vector<double> inSampleVariance;
};

// Splits the samples into even and odd halves, fits each ceiling model on one and evaluates it
// on the other (both ways, averaged); the BRDF and the `online` models are evaluated on all.
// With `pooled` (neighbours' samples in this pixel's square, each neighbour scaled to a unit
// integral by scaleToUnitIntegral; may be empty) the five fits are repeated on the fit half,
// scaled alike, plus
// `pooled`: the neighbours are independent of both halves, so the held-out score stays fair.
PixelResult evaluatePixel(std::span<const Sample> samples, std::span<const Model> online,
                          const std::vector<Sample>* pooled = nullptr);

// The equal-area square <-> hemisphere maps and tangent frame of passes/common (sampling.glsl,
// math.glsl), so samples can move between pixels' frames.
struct Vec3 {
  double x = 0, y = 0, z = 0;
};
Vec3 squareToHemisphere(double u, double v);
void hemisphereToSquare(const Vec3& w, double& u, double& v);  // for w.z >= 0
void orthonormalBasis(const Vec3& n, Vec3& t, Vec3& b);

struct Aggregate {
  int pixels = 0;
  // sum V_0 / (I^2 + eps) over sum V_m / (I^2 + eps): model 0's variance over this one's.
  std::optional<double> ratio;
  std::optional<double> medianRatio;  // the median of the per-pixel V_0 / V_m
};
// One Aggregate per model over the valid pixels where `include` is true (all when empty);
// `inSample`: the models' in-sample variances against the BRDF's.
std::vector<Aggregate> aggregate(std::span<const PixelResult> pixels,
                                 const std::vector<bool>& include = {}, bool inSample = false);

// Variance removed relative to what the ceiling removes: (1 - 1 / r) / (1 - 1 / ceiling);
// undefined when the ceiling removes nothing.
std::optional<double> ceilingFraction(std::optional<double> ratio, std::optional<double> ceiling);

}  // namespace guidegraph::cli::ceiling
