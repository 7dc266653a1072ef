// Image error metrics of a test image against a reference, per frame: MSE, relMSE, LDR-FLIP
// and HDR-FLIP (Andersson et al. 2020 and 2021), written per pixel to the `metrics` buffer,
// whose means parseErrorMetrics() reduces on the host, and shown as a magma error map.
//
// FLIP runs as separable filters: a horizontal dispatch (row tiles converted to YCxCz once in
// shared memory) and a vertical one that also computes the per-pixel error. LDR-FLIP is one
// such pair; HDR-FLIP is one pair per exposure. The exposure range depends on the reference's
// median luminance, which the GPU finds by radix selection (4 histogram passes of one byte
// each), so the exposure count is known only on the GPU: maxExposures pairs are recorded and
// those past the count return at once.
#include <algorithm>
#include <cmath>
#include <cstring>
#include <memory>
#include <numbers>

#include "ErrorMeasure/error_measure.h"
#include "ErrorMeasure/magma.h"
#include "common/format_defines.h"
#include "guidegraph/device.h"
#include "guidegraph/graph.h"
#include "guidegraph/registry.h"
#include "guidegraph/resource.h"

namespace guidegraph {

namespace {

// Mirrors MetricsHeader in error_measure.glsl.
struct MetricsHeader {
  uint32_t nonFinitePixels, exposureCount, exposuresWanted, width;
  float startExposure, stopExposure, exposureStep, medianLuminance;
  float maxLuminance;
  uint32_t height, pad0, pad1;
  uint32_t reserved[4];
};
static_assert(sizeof(MetricsHeader) == 64);
constexpr uint64_t kScratchBytes = (4 * 256 + 4) * sizeof(uint32_t);
// Rows (horizontal pass) or 8-row blocks (vertical pass) one FLIP workgroup walks: on
// lavapipe each workgroup launch costs several microseconds, even one that returns at once.
constexpr uint32_t kFlipRows = 16;

// FLIP's CSF parameters (paper, Table 1): each channel's filter is a1 G(b1) + a2 G(b2) with
// G(b)(x) = sqrt(pi / b) exp(-pi^2 x^2 / b), x in degrees. Y and Cx have one Gaussian.
struct CsfGaussians {
  float a1, b1, a2, b2;
};
constexpr CsfGaussians kCsfY{1.0f, 0.0047f, 0.0f, 1e-5f};
constexpr CsfGaussians kCsfCx{1.0f, 0.0053f, 0.0f, 1e-5f};
constexpr CsfGaussians kCsfCz{34.1f, 0.04f, 13.5f, 0.025f};
constexpr float kFeatureWidth = 0.082f;  // w: the feature detectors' width in degrees
constexpr float kPi = std::numbers::pi_v<float>;

float csfGaussian(float x2, float a, float b) {
  return a * std::sqrt(kPi / b) * std::exp(-kPi * kPi * x2 / b);
}

// One 1D factor of a 2D Gaussian term: the 2D term is the product of two of these, so each
// carries the square root of the amplitude.
float csfGaussianFactor(float x2, float a, float b) {
  return std::sqrt(a * std::sqrt(kPi / b)) * std::exp(-kPi * kPi * x2 / b);
}

// Sized by the widest Gaussian (b = 0.04): three standard deviations, in pixels.
int spatialFilterRadius(float ppd) {
  float widest = std::max({kCsfY.b1, kCsfCx.b1, kCsfCz.b1, kCsfY.b2, kCsfCx.b2, kCsfCz.b2});
  return int(std::ceil(3.0f * std::sqrt(widest / (2.0f * kPi * kPi)) * ppd));
}

// Colour maths for the host-side constant cmax (the shaders have their own in flip.glsl).
struct Vec3 {
  float x, y, z;
};

Vec3 linearRgbToXyz(Vec3 c) {
  return {(10135552.0f * c.x + 8788810.0f * c.y + 4435075.0f * c.z) / 24577794.0f,
          (2613072.0f * c.x + 8788810.0f * c.y + 887015.0f * c.z) / 12288897.0f,
          (1425312.0f * c.x + 8788810.0f * c.y + 70074185.0f * c.z) / 73733382.0f};
}

Vec3 xyzToHuntLab(Vec3 xyz) {
  auto f = [](float t) {
    const float delta = 6.0f / 29.0f;
    return t > delta * delta * delta ? std::cbrt(t) : t / (3.0f * delta * delta) + 4.0f / 29.0f;
  };
  float fx = f(xyz.x * 1.052156925f), fy = f(xyz.y), fz = f(xyz.z * 0.918357670f);
  float l = 116.0f * fy - 16.0f;
  return {l, 0.01f * l * 500.0f * (fx - fy), 0.01f * l * 200.0f * (fy - fz)};
}

// The reference's ACES fit as a ratio of quadratics (0.6 pre-exposure folded in).
constexpr float kAces[6] = {0.6f * 0.6f * 2.51f, 0.6f * 0.03f, 0.0f,
                            0.6f * 0.6f * 2.43f, 0.6f * 0.59f, 0.14f};

class ErrorMeasure : public RenderPass {
 public:
  static ParamSchema schema() {
    ParamSchema s;
    s.addChoice("metric", "flip", {"flip", "hdrflip", "relmse", "mse"},
                "the metric the error map shows (all four are computed every frame)");
    s.addBool("enabled", true,
              "when false the pass does no work and its outputs keep their last values (a "
              "bench's warm-up and training frames, which nobody scores)");
    s.addFloat("pixelsPerDegree", flipPixelsPerDegree(0.7, 3840.0, 0.7), 1.0, 1000.0,
               "viewing condition for FLIP: pixels per degree of visual angle (default: 0.7 m "
               "from a 0.7 m wide 3840-pixel display, as the FLIP reference)")
        .recompiles = true;
    s.addFloat("relMseEpsilon", 0.01, 1e-9, 1e9,
               "relMSE = mean over pixels and RGB of (t - r)^2 / (r^2 + epsilon)");
    s.addChoice("hdrExposureRange", "auto", {"auto", "manual"},
                "HDR-FLIP exposures: auto as in the paper (from the reference's maximum and "
                "median luminance), manual from startExposure to stopExposure");
    s.addFloat("startExposure", -4.0, -100.0, 100.0, "manual range: first exposure (stops)");
    s.addFloat("stopExposure", 4.0, -100.0, 100.0, "manual range: last exposure (stops)");
    s.addInt("maxExposures", 32, 2, 256,
             "cap on HDR-FLIP's exposure count (about one per stop of the range); work is "
             "recorded for this many, unused ones return at once");
    s.addFloat("errorMapScale", 1.0, 1e-9, 1e9,
               "mse and relmse maps show clamp(error * scale, 0, 1); FLIP maps are unscaled");
    return s;
  }

  void reflect(Reflection& r) const override {
    r.addInput("reference", "reference image, linear RGB (rgba32f, rgba16f or rgba8)");
    r.addInput("test", "test image, linear RGB (rgba32f, rgba16f or rgba8)");
    r.addOutput("errorMap", "the chosen metric's per-pixel error in the magma colour map")
        .format(Format::RGBA8Unorm);
    r.addOutputBuffer("metrics",
                      "64-byte header, then per pixel: squared error, relative squared error, "
                      "LDR-FLIP, HDR-FLIP (floats; read with parseErrorMetrics)")
        .bytesPerPixel(16)
        .bytes(sizeof(MetricsHeader));
    r.addInternalBuffer("scratch", "median-luminance radix selection").bytes(kScratchBytes);
    // A buffer, not textures: the vertical pass reads ~80 taps per pixel, and storage buffer
    // loads are far cheaper than image loads on lavapipe.
    r.addInternalBuffer("filtered", "horizontal CSF and feature filter results (4 vec4/pixel)")
        .bytesPerPixel(64);
  }

  void compile(CompileContext& ctx) override {
    ShaderDefines defines = ctx.defines;
    defines["REFERENCE_FORMAT"] = rgbaFloatQualifier(ctx.inputFormat("reference"), "reference");
    defines["TEST_FORMAT"] = rgbaFloatQualifier(ctx.inputFormat("test"), "test");
    FlipFilters filters = flipFilters(params().getFloat("pixelsPerDegree"));
    defines["SPATIAL_RADIUS"] = std::to_string(filters.spatialRadius);
    defines["FEATURE_RADIUS"] = std::to_string(filters.featureRadius);
    defines["FLIP_ROWS"] = std::to_string(kFlipRows);
    weights_ = std::make_unique<HostBuffer>(ctx.device, filters.weights.size() * sizeof(float),
                                            name() + ".weights");
    weights_->write(std::span<const float>(filters.weights));
    std::vector<float> magma;
    for (const auto& c : kMagma) magma.insert(magma.end(), {c[0], c[1], c[2], 1.0f});
    magma_ =
        std::make_unique<HostBuffer>(ctx.device, magma.size() * sizeof(float), name() + ".magma");
    magma_->write(std::span<const float>(magma));

    auto program = [&](const char* file) {
      return std::make_unique<ComputeProgram>(ctx.device, ctx.shaders,
                                              std::string("ErrorMeasure/") + file, defines);
    };
    clear_ = program("ErrorMeasureClear.comp");
    pixel_ = program("ErrorMeasurePixel.comp");
    histogram_ = program("ErrorMeasureHistogram.comp");
    select_ = program("ErrorMeasureSelect.comp");
    horizontal_ = program("FlipHorizontal.comp");
    vertical_ = program("FlipVertical.comp");
    map_ = program("ErrorMap.comp");
  }

  void execute(ExecuteContext& ctx) override {
    if (!params().getBool("enabled")) return;
    bool automatic = params().getString("hdrExposureRange") == "auto";
    float start = params().getFloat("startExposure"), stop = params().getFloat("stopExposure");
    if (!automatic && start > stop) {
      throw Error(name() + ": startExposure (" + std::to_string(start) +
                  ") must not exceed stopExposure (" + std::to_string(stop) + ")");
    }
    uint32_t w = ctx.width, h = ctx.height;
    // Every stage reads its ports and parameters by name; width and height bound the grid.
    for (ComputeProgram* p : stages()) {
      p->setConstants(params());
      ctx.bind(*p);
      if (p->hasConstant("width")) p->setConstant("width", w);
      if (p->hasConstant("height")) p->setConstant("height", h);
    }
    select_->setConstant("toneMapKnee", flipToneMapKnee());
    vertical_->setConstant("cmax", flipMaxColorDistance());
    for (ComputeProgram* p : {horizontal_.get(), vertical_.get()})
      p->set("weights", weights_->buffer());
    map_->set("magma", magma_->buffer());

    clear_->dispatch(ctx.cmd, 4 * 256);
    pixel_->dispatch(ctx.cmd, w, h);
    for (uint32_t digit = 0; digit < 4; ++digit) {
      if (digit > 0) {
        histogram_->setConstant("digit", digit);
        histogram_->dispatch(ctx.cmd, w, h);
      }
      select_->setConstant("digit", digit);
      select_->dispatch(ctx.cmd, 1);
    }

    // Pass 0 is LDR-FLIP, then one per HDR exposure slot.
    uint32_t evaluations = 1 + uint32_t(params().getInt("maxExposures"));
    for (uint32_t i = 0; i < evaluations; ++i) {
      for (ComputeProgram* p : {horizontal_.get(), vertical_.get()}) {
        p->setConstant("hdr", i > 0 ? 1 : 0);
        p->setConstant("exposure", i > 0 ? i - 1 : 0);
        p->dispatch(ctx.cmd, w, (h + kFlipRows - 1) / kFlipRows);
      }
    }

    map_->dispatch(ctx.cmd, w, h);
  }

 private:
  std::vector<ComputeProgram*> stages() const {
    return {clear_.get(),      pixel_.get(),    histogram_.get(), select_.get(),
            horizontal_.get(), vertical_.get(), map_.get()};
  }

  std::unique_ptr<HostBuffer> weights_, magma_;
  std::unique_ptr<ComputeProgram> clear_, pixel_, histogram_, select_, horizontal_, vertical_, map_;
};

}  // namespace

double flipPixelsPerDegree(double distanceMeters, double widthPixels, double widthMeters) {
  return distanceMeters * (widthPixels / widthMeters) * (std::numbers::pi / 180.0);
}

FlipFilters flipFilters(float ppd) {
  FlipFilters f;
  f.spatialRadius = spatialFilterRadius(ppd);
  int spatialTaps = 2 * f.spatialRadius + 1;
  // Y and Cx: one Gaussian each, normalised to sum 1. Cz: its two Gaussians are separated
  // (each a product of two 1D factors) and scaled together so the 2D filter sums to 1.
  std::vector<float> spatial(4 * size_t(spatialTaps));
  float sumY = 0, sumCx = 0, sumCz1 = 0, sumCz2 = 0;
  for (int i = 0; i < spatialTaps; ++i) {
    float x = float(i - f.spatialRadius) / ppd;  // degrees
    float x2 = x * x;
    float* t = &spatial[4 * size_t(i)];
    t[0] = csfGaussian(x2, kCsfY.a1, kCsfY.b1);
    t[1] = csfGaussian(x2, kCsfCx.a1, kCsfCx.b1);
    t[2] = csfGaussianFactor(x2, kCsfCz.a1, kCsfCz.b1);
    t[3] = csfGaussianFactor(x2, kCsfCz.a2, kCsfCz.b2);
    sumY += t[0];
    sumCx += t[1];
    sumCz1 += t[2];
    sumCz2 += t[3];
  }
  float czNorm = 1.0f / std::sqrt(sumCz1 * sumCz1 + sumCz2 * sumCz2);
  for (int i = 0; i < spatialTaps; ++i) {
    float* t = &spatial[4 * size_t(i)];
    t[0] /= sumY;
    t[1] /= sumCx;
    t[2] *= czNorm;
    t[3] *= czNorm;
  }

  // Edge and point detectors: first and second derivatives of a Gaussian of standard
  // deviation w / 2 degrees. The Gaussian sums to 1; each derivative's positive and negative
  // lobes sum to +1 and -1.
  float sigma = 0.5f * kFeatureWidth * ppd;  // pixels
  f.featureRadius = int(std::ceil(3.0f * sigma));
  int featureTaps = 2 * f.featureRadius + 1;
  std::vector<float> feature(4 * size_t(featureTaps), 0.0f);
  float gSum = 0, dPositive = 0, dNegative = 0, ddPositive = 0, ddNegative = 0;
  for (int i = 0; i < featureTaps; ++i) {
    float x = float(i - f.featureRadius);
    float g = std::exp(-(x * x) / (2.0f * sigma * sigma));
    float dg = -x * g;
    float ddg = (x * x / (sigma * sigma) - 1.0f) * g;
    gSum += g;
    (dg > 0 ? dPositive : dNegative) += std::abs(dg);
    (ddg > 0 ? ddPositive : ddNegative) += std::abs(ddg);
    float* t = &feature[4 * size_t(i)];
    t[0] = g;
    t[1] = dg;
    t[2] = ddg;
  }
  for (int i = 0; i < featureTaps; ++i) {
    float* t = &feature[4 * size_t(i)];
    t[0] /= gSum;
    t[1] /= t[1] > 0 ? dPositive : dNegative;
    t[2] /= t[2] > 0 ? ddPositive : ddNegative;
  }
  f.weights = std::move(spatial);
  f.weights.insert(f.weights.end(), feature.begin(), feature.end());
  return f;
}

float flipMaxColorDistance() {
  Vec3 green = xyzToHuntLab(linearRgbToXyz({0, 1, 0}));
  Vec3 blue = xyzToHuntLab(linearRgbToXyz({0, 0, 1}));
  float hyab = std::abs(green.x - blue.x) + std::hypot(green.y - blue.y, green.z - blue.z);
  return std::pow(hyab, 0.7f);
}

float flipToneMapKnee() {
  // aces(x) = t solved for x: (c0 - t c3) x^2 + (c1 - t c4) x + (c2 - t c5) = 0, larger root.
  const float t = 0.85f;
  float a = kAces[0] - t * kAces[3], b = kAces[1] - t * kAces[4], c = kAces[2] - t * kAces[5];
  float mid = -0.5f * b / a;
  return mid + std::sqrt(mid * mid - c / a);
}

double ErrorMetrics::value(const std::string& metric) const {
  if (metric == "mse") return mse;
  if (metric == "relmse") return relMse;
  if (metric == "flip") return flip;
  if (metric == "hdrflip") return hdrFlip;
  throw Error("unknown metric '" + metric + "'; expected flip, hdrflip, relmse or mse");
}

ErrorMetrics parseErrorMetrics(std::span<const uint8_t> bytes) {
  MetricsHeader header;
  if (bytes.size() < sizeof(header)) {
    throw Error("ErrorMeasure metrics: " + std::to_string(bytes.size()) +
                " bytes, shorter than the " + std::to_string(sizeof(header)) + "-byte header");
  }
  std::memcpy(&header, bytes.data(), sizeof(header));
  uint64_t pixels = uint64_t(header.width) * header.height;
  if (pixels == 0) {
    throw Error("ErrorMeasure metrics: no frame measured yet (execute the graph first)");
  }
  if (sizeof(header) + 16 * pixels > bytes.size()) {
    throw Error("ErrorMeasure metrics: the header announces " + std::to_string(header.width) + "x" +
                std::to_string(header.height) + " pixels (" +
                std::to_string(sizeof(header) + 16 * pixels) + " bytes) but the buffer has " +
                std::to_string(bytes.size()) + " bytes");
  }
  // Copied out rather than cast: the span need not be aligned for floats.
  std::vector<float> values(4 * pixels);
  std::memcpy(values.data(), bytes.data() + sizeof(header), values.size() * sizeof(float));

  ErrorMetrics m;
  m.pixels = pixels;
  double se = 0, relSe = 0, flip = 0, hdrFlip = 0;
  uint64_t valid = 0;
  for (uint64_t i = 0; i < pixels; ++i) {
    const float* v = values.data() + 4 * i;
    if (v[0] >= 0.0f) {  // -1 marks pixels with a non-finite input
      se += v[0];
      relSe += v[1];
      ++valid;
    }
    flip += v[2];
    hdrFlip += v[3];
  }
  // With no valid pixel at all the squared errors are unbounded.
  m.mse = valid ? se / double(valid) : INFINITY;
  m.relMse = valid ? relSe / double(valid) : INFINITY;
  m.flip = flip / double(pixels);
  m.hdrFlip = hdrFlip / double(pixels);
  m.nonFinitePixels = pixels - valid;
  m.startExposure = header.startExposure;
  m.stopExposure = header.stopExposure;
  m.exposures = header.exposureCount;
  m.exposuresWanted = header.exposuresWanted;
  m.medianLuminance = header.medianLuminance;
  m.maxLuminance = header.maxLuminance;
  return m;
}

void registerErrorMeasure(PassRegistry& registry) {
  registry.add<ErrorMeasure>("ErrorMeasure",
                             "Error metrics of a test image against a reference: MSE, relMSE, "
                             "LDR-FLIP and HDR-FLIP per pixel (means via parseErrorMetrics), "
                             "and a magma error map of the chosen one.");
}

}  // namespace guidegraph
