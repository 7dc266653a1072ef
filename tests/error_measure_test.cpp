// ErrorMeasure and ImageLoader on crafted image pairs whose metrics have closed forms,
// computed here independently in double precision.
#include <algorithm>
#include <cmath>
#include <cstring>

#include "error_measure_helpers.h"
#include "guidegraph/resource.h"

namespace guidegraph::test {
namespace {

using ::testing::HasSubstr;

// --- An independent double-precision FLIP for uniform images (no edges, no points: the
// feature error is 0, so FLIP is the remapped colour error of the two colours). ---
struct Rgb {
  double r, g, b;
};

Rgb toXyz(Rgb c) {
  // sRGB (D65) primaries.
  return {0.4123908 * c.r + 0.3575843 * c.g + 0.1804808 * c.b,
          0.2126390 * c.r + 0.7151687 * c.g + 0.0721923 * c.b,
          0.0193308 * c.r + 0.1191948 * c.g + 0.9505322 * c.b};
}

Rgb huntLab(Rgb c) {
  Rgb xyz = toXyz(c);
  auto f = [](double t) {
    double d = 6.0 / 29.0;
    return t > d * d * d ? std::cbrt(t) : t / (3 * d * d) + 4.0 / 29.0;
  };
  double fx = f(xyz.r / 0.950428545), fy = f(xyz.g), fz = f(xyz.b / 1.088900371);
  double l = 116 * fy - 16;
  return {l, 0.01 * l * 500 * (fx - fy), 0.01 * l * 200 * (fy - fz)};
}

double hyab(Rgb a, Rgb b) {
  return std::abs(a.r - b.r) + std::hypot(a.g - b.g, a.b - b.b);
}

double uniformFlip(Rgb reference, Rgb test) {
  auto clamp01 = [](Rgb c) {
    return Rgb{std::clamp(c.r, 0.0, 1.0), std::clamp(c.g, 0.0, 1.0), std::clamp(c.b, 0.0, 1.0)};
  };
  double cmax = std::pow(hyab(huntLab({0, 1, 0}), huntLab({0, 0, 1})), 0.7);
  double pccmax = 0.4 * cmax;
  double d = std::pow(hyab(huntLab(clamp01(reference)), huntLab(clamp01(test))), 0.7);
  return d < pccmax ? d * 0.95 / pccmax : 0.95 + (d - pccmax) / (cmax - pccmax) * 0.05;
}

double aces(double x) {
  x *= 0.6;
  return (x * (2.51 * x + 0.03)) / (x * (2.43 * x + 0.59) + 0.14);
}

Rgb exposeAndToneMap(Rgb c, double scale) {
  return {aces(c.r * scale), aces(c.g * scale), aces(c.b * scale)};
}

double luminance(Rgb c) {
  return 0.2126 * c.r + 0.7152 * c.g + 0.0722 * c.b;
}

// aces(x) = 0.85 for the larger root x.
double toneMapKnee() {
  double lo = 0, hi = 100;
  for (int i = 0; i < 200; ++i) {
    double mid = 0.5 * (lo + hi);
    (aces(mid) < 0.85 ? lo : hi) = mid;
  }
  return lo;
}

// Deterministic pseudo-random HDR content.
Image patternImage(uint32_t w, uint32_t h, float scale) {
  Image image{w, h, 3, {}};
  for (uint32_t y = 0; y < h; ++y) {
    for (uint32_t x = 0; x < w; ++x) {
      for (int c = 0; c < 3; ++c) {
        float v = 0.5f + 0.5f * std::sin(0.37f * float(x) + 1.3f * float(c)) *
                             std::cos(0.23f * float(y) - 0.7f * float(c));
        image.pixels.push_back(scale * v * v);
      }
    }
  }
  return image;
}

class ErrorMeasureCrafted : public ErrorMeasureTest {};

TEST_F(ErrorMeasureCrafted, IdenticalImagesScoreExactlyZero) {
  Image image = patternImage(40, 24, 6.0f);
  ErrorMetrics m = measure(image, image);
  EXPECT_EQ(m.mse, 0.0);
  EXPECT_EQ(m.relMse, 0.0);
  EXPECT_EQ(m.flip, 0.0);
  EXPECT_EQ(m.hdrFlip, 0.0);
  EXPECT_EQ(m.nonFinitePixels, 0u);
  EXPECT_EQ(m.pixels, 40u * 24u);
  // The FLIP map of no error is magma's first entry everywhere.
  std::vector<float> map = readTexture(device, graph->texture("measure.errorMap"));
  EXPECT_NEAR(map[0], 0.001462, 0.5 / 255);
  EXPECT_NEAR(map[2], 0.013866, 0.5 / 255);
}

TEST_F(ErrorMeasureCrafted, ConstantOffsetGivesClosedFormMseAndRelMse) {
  Rgb r{0.2, 0.4, 0.6};
  const double offset = 0.1, eps = 0.05;
  ErrorMetrics m = measure(uniformImage(17, 9, 0.2f, 0.4f, 0.6f),
                           uniformImage(17, 9, 0.3f, 0.5f, 0.7f), R"({"relMseEpsilon": 0.05})");
  double relMse = (offset * offset) *
                  (1 / (r.r * r.r + eps) + 1 / (r.g * r.g + eps) + 1 / (r.b * r.b + eps)) / 3;
  EXPECT_NEAR(m.mse, offset * offset, 1e-7);
  EXPECT_NEAR(m.relMse, relMse, 1e-6 * relMse);
}

TEST_F(ErrorMeasureCrafted, OneBrightPixelGivesValueSquaredOverPixels) {
  const uint32_t w = 32, h = 16;
  const float value = 7.5f;
  Image black = uniformImage(w, h, 0, 0, 0), bright = black;
  size_t pixel = 5 * w + 11;
  for (int c = 0; c < 3; ++c) bright.pixels[3 * pixel + c] = value;
  ErrorMetrics m = measure(black, bright);
  EXPECT_NEAR(m.mse, double(value) * value / (w * h), 1e-9);
  // relMSE: that pixel scores value^2 / epsilon (0.01) per channel.
  EXPECT_NEAR(m.relMse, double(value) * value / 0.01 / (w * h), 1e-4);
  EXPECT_GT(m.flip, 0.0);
}

TEST_F(ErrorMeasureCrafted, BlackAgainstWhiteIsTheRemappedHyabDistance) {
  ErrorMetrics m = measure(uniformImage(24, 24, 0, 0, 0), uniformImage(24, 24, 1, 1, 1));
  // Not 1: HyAB(black, white) = 100 is below cmax, the green-blue distance, so LDR-FLIP is
  // 0.95 + (100^0.7 - 0.4 cmax) / (0.6 cmax) * 0.05, about 0.967.
  double expected = uniformFlip({0, 0, 0}, {1, 1, 1});
  EXPECT_NEAR(expected, 0.9674, 1e-3);
  EXPECT_NEAR(m.flip, expected, 2e-4);
  // HDR-FLIP of an all-black reference has no exposure range: one exposure, 0 (scale 1).
  EXPECT_EQ(m.startExposure, 0.0f);
  EXPECT_EQ(m.stopExposure, 0.0f);
  EXPECT_NEAR(m.hdrFlip, uniformFlip({0, 0, 0}, exposeAndToneMap({1, 1, 1}, 1.0)), 2e-4);
}

TEST_F(ErrorMeasureCrafted, UniformColoursMatchTheClosedFormInLdrAndHdr) {
  Rgb r{0.5, 0.25, 0.1}, t{0.4, 0.3, 0.2};
  ErrorMetrics m =
      measure(uniformImage(20, 12, 0.5f, 0.25f, 0.1f), uniformImage(20, 12, 0.4f, 0.3f, 0.2f));
  EXPECT_NEAR(m.flip, uniformFlip(r, t), 2e-4);
  // A uniform reference has max = median: both exposures map its luminance to the knee.
  double scale = toneMapKnee() / luminance(r);
  EXPECT_NEAR(m.startExposure, std::log2(scale), 1e-4);
  EXPECT_EQ(m.exposures, 2u);
  EXPECT_NEAR(m.hdrFlip, uniformFlip(exposeAndToneMap(r, scale), exposeAndToneMap(t, scale)), 2e-4);
  // A manual range of one exposure, 2 stops: max over the two identical exposures.
  m = measure(uniformImage(20, 12, 0.5f, 0.25f, 0.1f), uniformImage(20, 12, 0.4f, 0.3f, 0.2f),
              R"({"hdrExposureRange": "manual", "startExposure": 2, "stopExposure": 2})");
  EXPECT_NEAR(m.hdrFlip, uniformFlip(exposeAndToneMap(r, 4.0), exposeAndToneMap(t, 4.0)), 2e-4);
}

TEST_F(ErrorMeasureCrafted, ExposureRangeUsesTheExactMedianAndMaximum) {
  // Red-only pixels: the luminance is one float product, 0.2126f * red, on GPU and CPU alike.
  const uint32_t w = 37, h = 23;
  Image image{w, h, 3, {}};
  std::vector<float> luminances;
  uint32_t state = 12345;
  for (uint32_t i = 0; i < w * h; ++i) {
    state = state * 1664525u + 1013904223u;
    float red = i % 7 == 0 ? 0.0f : float(state >> 8) / float(1 << 24) * 50.0f;
    if (i % 11 == 0) red = 3.0f;  // duplicates
    image.pixels.insert(image.pixels.end(), {red, 0.0f, 0.0f});
    luminances.push_back(0.2126f * red);
  }
  std::vector<float> sorted = luminances;
  std::nth_element(sorted.begin(), sorted.begin() + sorted.size() / 2, sorted.end());
  float median = sorted[sorted.size() / 2];
  float maximum = *std::max_element(luminances.begin(), luminances.end());
  ErrorMetrics m = measure(image, image);
  EXPECT_EQ(m.medianLuminance, median);
  EXPECT_EQ(m.maxLuminance, maximum);
  float knee = flipToneMapKnee();
  EXPECT_NEAR(knee, toneMapKnee(), 1e-5);
  EXPECT_FLOAT_EQ(m.startExposure, std::log2(knee / maximum));
  EXPECT_FLOAT_EQ(m.stopExposure, std::log2(knee / median));
  EXPECT_EQ(m.exposures, uint32_t(std::max(2.0f, std::ceil(m.stopExposure - m.startExposure))));
}

TEST_F(ErrorMeasureCrafted, MostlyBlackReferenceUsesTheDimmestNonZeroLuminance) {
  Image image = uniformImage(8, 8, 0, 0, 0);
  image.pixels[3 * 10] = 0.5f;  // red only: luminance 0.2126f * 0.5f
  image.pixels[3 * 20] = 4.0f;
  ErrorMetrics m = measure(image, image);
  EXPECT_EQ(m.medianLuminance, 0.2126f * 0.5f);
  EXPECT_TRUE(std::isfinite(m.stopExposure));
}

TEST_F(ErrorMeasureCrafted, NonFinitePixelsAreLeftOutOfMseAndMaximalInFlip) {
  const uint32_t w = 16, h = 16;
  Image reference = patternImage(w, h, 1.0f), test = reference;
  test.pixels[3 * 40 + 1] = NAN;
  test.pixels[3 * 200 + 2] = INFINITY;
  ErrorMetrics m = measure(reference, test, R"({"metric": "mse"})");
  EXPECT_EQ(m.nonFinitePixels, 2u);
  EXPECT_EQ(m.mse, 0.0);  // the other pixels are identical
  EXPECT_EQ(m.relMse, 0.0);
  // Each bad pixel scores 1; its neighbours see it as black, so the mean is a little higher.
  EXPECT_TRUE(std::isfinite(m.flip));
  EXPECT_GE(m.flip, 2.0 / (w * h));
  EXPECT_LT(m.flip, 0.2);
  EXPECT_TRUE(std::isfinite(m.hdrFlip));
  EXPECT_GE(m.hdrFlip, 2.0 / (w * h));
  // The mse map shows them at the top of the colour map.
  std::vector<float> map = readTexture(device, graph->texture("measure.errorMap"));
  EXPECT_NEAR(map[4 * 40 + 0], 0.987053, 0.5 / 255);
  EXPECT_NEAR(map[4 * 41 + 0], 0.001462, 0.5 / 255);
}

TEST_F(ErrorMeasureCrafted, FiltersAreNormalisedAndSizedByPixelsPerDegree) {
  FlipFilters f = flipFilters(float(flipPixelsPerDegree(0.7, 3840, 0.7)));
  EXPECT_EQ(f.spatialRadius, 10);  // ceil(3 sqrt(0.04 / (2 pi^2)) 67.02)
  EXPECT_EQ(f.featureRadius, 9);   // ceil(3 * 0.5 * 0.082 * 67.02)
  ASSERT_EQ(f.weights.size(), 4u * (21 + 19));
  double y = 0, cx = 0, cz1 = 0, cz2 = 0, g = 0, dPositive = 0, ddNegative = 0;
  for (int i = 0; i < 21; ++i) {
    y += f.weights[4 * i];
    cx += f.weights[4 * i + 1];
    cz1 += f.weights[4 * i + 2];
    cz2 += f.weights[4 * i + 3];
  }
  for (int i = 21; i < 40; ++i) {
    g += f.weights[4 * i];
    dPositive += std::max(0.0f, f.weights[4 * i + 1]);
    ddNegative += std::min(0.0f, f.weights[4 * i + 2]);
  }
  EXPECT_NEAR(y, 1.0, 1e-6);
  EXPECT_NEAR(cx, 1.0, 1e-6);
  EXPECT_NEAR(cz1 * cz1 + cz2 * cz2, 1.0, 1e-6);  // the separated 2D Cz filter sums to 1
  EXPECT_NEAR(g, 1.0, 1e-6);
  EXPECT_NEAR(dPositive, 1.0, 1e-6);
  EXPECT_NEAR(ddNegative, -1.0, 1e-6);
}

TEST_F(ErrorMeasureCrafted, ManualRangeMustBeOrdered) {
  Image image = uniformImage(4, 4, 1, 1, 1);
  EXPECT_THAT(
      [&] {
        try {
          measure(image, image,
                  R"({"hdrExposureRange": "manual", "startExposure": 3, "stopExposure": 1})");
        } catch (const Error& e) {
          return std::string(e.what());
        }
        return std::string();
      }(),
      HasSubstr("must not exceed stopExposure"));
}

class ImageLoaderPass : public ErrorMeasureTest {
 protected:
  // The error of building the graph and running one frame with pass 'ref' loading `file`.
  std::string loadError(const Json& file, uint32_t w, uint32_t h) {
    try {
      graph = makeGraph(errorMeasureGraph(), w, h);
      graph->setParam("ref", "file", file);
      graph->execute();
    } catch (const Error& e) {
      return e.what();
    }
    return "";
  }
};

TEST_F(ImageLoaderPass, ErrorsNameThePassTheParameterAndTheFile) {
  auto d = tempDir("image-loader");
  std::string missing = loadError((d / "nowhere.exr").string(), 8, 8);
  EXPECT_THAT(missing, HasSubstr("ImageLoader 'ref': parameter 'file': "));
  EXPECT_THAT(missing, HasSubstr("nowhere.exr: image file not found"));
  saveImage(d / "small.exr", uniformImage(4, 2, 1, 1, 1));
  std::string small = loadError((d / "small.exr").string(), 8, 8);
  EXPECT_THAT(small, HasSubstr("ImageLoader 'ref': parameter 'file': "));
  EXPECT_THAT(small, HasSubstr("small.exr: image is 4x2 but the graph runs at 8x8"));
  EXPECT_THAT(loadError(3, 8, 8),
              HasSubstr("passes.ref.params.file: expected a file path (a string), got 3"));
  // In the graph file the pass fails when the graph is built, naming the graph and the pass.
  EXPECT_THAT(compileError(R"({"passes": {"ref": {"type": "ImageLoader",
    "params": {"file": "/nowhere/at/all.png"}}}, "outputs": ["ref.color"]})"),
              HasSubstr("passes.ref (ImageLoader): ImageLoader 'ref': parameter 'file': "));
}

TEST(PathParam, IsAStringOfBoundedLengthWithoutNul) {
  ParamSchema schema;
  schema.addPath("file", "", "a file");
  EXPECT_EQ(schema.check("file", "images/a.exr"), "");
  EXPECT_EQ(schema.check("file", ""), "");
  EXPECT_THAT(schema.check("file", true), HasSubstr("expected a file path (a string), got true"));
  EXPECT_THAT(schema.check("file", std::string(kMaxPathParamBytes + 1, 'a')),
              HasSubstr("at most 4096 bytes, got 4097 bytes"));
  EXPECT_THAT(schema.check("file", std::string("a\0b", 3)), HasSubstr("NUL"));
  EXPECT_EQ(schema.parseText("file", "0.5"), Json("0.5"));  // a file named 0.5 stays text
}

TEST_F(ImageLoaderPass, RelativePathsInAGraphFileAreBesideIt) {
  auto d = tempDir("image-loader-relative");
  std::filesystem::create_directories(d / "images");
  saveImage(d / "images" / "a.exr", uniformImage(2, 2, 0.5f, 0.25f, 1.0f));
  graph = makeGraph(R"({"passes": {"ref": {"type": "ImageLoader",
    "params": {"file": "images/a.exr"}}}, "outputs": ["ref.color"]})",
                    2, 2, (d / "graph.json").string());
  graph->execute();
  EXPECT_FLOAT_EQ(readTexture(device, graph->texture("ref.color"))[1], 0.25f);
}

TEST_F(ImageLoaderPass, AChangedFileIsLoadedAtTheNextFrame) {
  auto d = tempDir("image-loader-reload");
  saveImage(d / "a.exr", uniformImage(2, 2, 1.0f, 1.0f, 1.0f));
  saveImage(d / "b.exr", uniformImage(2, 2, 2.0f, 2.0f, 2.0f));
  graph =
      makeGraph(R"({"passes": {"ref": {"type": "ImageLoader"}}, "outputs": ["ref.color"]})", 2, 2);
  graph->setParam("ref", "file", (d / "a.exr").string());
  graph->execute();
  EXPECT_FLOAT_EQ(readTexture(device, graph->texture("ref.color"))[0], 1.0f);
  graph->setParam("ref", "file", (d / "b.exr").string());
  graph->execute();
  EXPECT_FLOAT_EQ(readTexture(device, graph->texture("ref.color"))[0], 2.0f);
  // A bad file at run time keeps the pass's last image: the next good one loads again.
  graph->setParam("ref", "file", (d / "missing.exr").string());
  EXPECT_THROW(graph->execute(), Error);
  graph->setParam("ref", "file", (d / "a.exr").string());
  graph->execute();
  EXPECT_FLOAT_EQ(readTexture(device, graph->texture("ref.color"))[0], 1.0f);
}

TEST_F(ImageLoaderPass, UnsetFileFailsAtExecute) {
  graph = makeGraph(errorMeasureGraph(), 4, 4);
  EXPECT_THROW(graph->execute(), Error);
}

TEST_F(ImageLoaderPass, ExrIsLinearAndPngIsSrgbDecoded) {
  auto d = tempDir("image-loader-formats");
  Image image{2, 1, 4, {0.5f, 2.0f, -1.0f, 0.25f, 0.0f, 1.0f, 0.5f, 1.0f}};
  saveImage(d / "a.exr", image);
  saveImage(d / "a.png", image);
  ErrorMetrics m = measureFiles(d / "a.exr", d / "a.png", 2, 1);
  (void)m;
  std::vector<float> exr = readTexture(device, graph->texture("ref.color"));
  std::vector<float> png = readTexture(device, graph->texture("test.color"));
  EXPECT_EQ(exr, image.pixels);
  auto linear = [](double s) {
    return s <= 0.04045 ? s / 12.92 : std::pow((s + 0.055) / 1.055, 2.4);
  };
  EXPECT_NEAR(png[0], linear(0.5), 0.003);  // 8-bit quantised
  EXPECT_NEAR(png[1], 1.0, 1e-6);           // clamped when written
  EXPECT_NEAR(png[2], 0.0, 1e-6);
  EXPECT_NEAR(png[3], 0.25, 0.5 / 255);  // alpha stays as stored
}

// --- parseErrorMetrics on crafted bytes: no device needed. ---

// A metrics buffer for a w x h frame: header words set by the test, pixels 4 floats each.
std::vector<uint8_t> metricsBytes(uint32_t w, uint32_t h, const std::vector<float>& pixels) {
  std::vector<uint8_t> bytes(64 + pixels.size() * sizeof(float));
  auto put = [&](size_t word, const void* value) { std::memcpy(&bytes[4 * word], value, 4); };
  uint32_t exposures = 3, wanted = 5;
  float start = -2.0f, stop = 1.5f, median = 0.25f, maxLum = 8.0f;
  put(1, &exposures);
  put(2, &wanted);
  put(3, &w);
  put(4, &start);
  put(5, &stop);
  put(7, &median);
  put(8, &maxLum);
  put(9, &h);
  std::memcpy(bytes.data() + 64, pixels.data(), pixels.size() * sizeof(float));
  return bytes;
}

std::string parseError(const std::vector<uint8_t>& bytes) {
  try {
    parseErrorMetrics(bytes);
  } catch (const Error& e) {
    return e.what();
  }
  return "";
}

TEST(ParseErrorMetrics, ReducesPixelsAndCopiesTheHeader) {
  // Two pixels; the second has a non-finite input (-1 squared errors).
  std::vector<uint8_t> bytes =
      metricsBytes(2, 1, {0.5f, 0.25f, 0.1f, 0.3f, -1.0f, -1.0f, 1.0f, 1.0f});
  ErrorMetrics m = parseErrorMetrics(bytes);
  EXPECT_EQ(m.pixels, 2u);
  EXPECT_EQ(m.nonFinitePixels, 1u);
  EXPECT_DOUBLE_EQ(m.mse, 0.5);
  EXPECT_DOUBLE_EQ(m.relMse, 0.25);
  EXPECT_NEAR(m.flip, 0.55, 1e-7);
  EXPECT_NEAR(m.hdrFlip, 0.65, 1e-7);
  EXPECT_EQ(m.exposures, 3u);
  EXPECT_EQ(m.exposuresWanted, 5u);
  EXPECT_FLOAT_EQ(m.startExposure, -2.0f);
  EXPECT_FLOAT_EQ(m.stopExposure, 1.5f);
  EXPECT_FLOAT_EQ(m.medianLuminance, 0.25f);
  EXPECT_FLOAT_EQ(m.maxLuminance, 8.0f);
}

TEST(ParseErrorMetrics, NoValidPixelGivesInfiniteMse) {
  ErrorMetrics m = parseErrorMetrics(metricsBytes(1, 1, {-1.0f, -1.0f, 1.0f, 1.0f}));
  EXPECT_TRUE(std::isinf(m.mse));
  EXPECT_TRUE(std::isinf(m.relMse));
  EXPECT_DOUBLE_EQ(m.flip, 1.0);
}

TEST(ParseErrorMetrics, ShortOrUnmeasuredBuffersAreClearErrors) {
  EXPECT_THAT(parseError(std::vector<uint8_t>(10)), HasSubstr("shorter than the 64-byte header"));
  EXPECT_THAT(parseError(std::vector<uint8_t>(64 + 16)), HasSubstr("no frame measured yet"));
  std::vector<uint8_t> truncated = metricsBytes(2, 2, std::vector<float>(16, 0.0f));
  truncated.resize(truncated.size() - 4);
  EXPECT_THAT(parseError(truncated),
              HasSubstr("announces 2x2 pixels (128 bytes) but the buffer has 124 bytes"));
}

}  // namespace
}  // namespace guidegraph::test
