// SVGF on synthetic G-buffers written from the host (constant input, depth and normal edges,
// a moving occluder, non-finite input), on the Cornell box against a converged reference,
// and a smoke test of `guidegraph bench-flicker`.
#include "SVGF/svgf.h"

#include <algorithm>
#include <cmath>
#include <fstream>
#include <map>
#include <sstream>

#include "flicker_bench.h"
#include "guidegraph/gpu_scene.h"
#include "guidegraph/resource.h"
#include "test_common.h"

namespace guidegraph::test {
namespace {

struct HostChannel {
  const char* name;
  Format format;
};

constexpr HostChannel kHostChannels[] = {
    {"diffuseIllumination", Format::RGBA32F},
    {"specularIllumination", Format::RGBA32F},
    {"diffuseAlbedo", Format::RGBA16F},
    {"specularAlbedo", Format::RGBA16F},
    {"emissive", Format::RGBA16F},
    {"normW", Format::RGBA32F},
    {"linearZ", Format::RG32F},
    {"mvec", Format::RG32F},
};

// SVGF's inputs as graph outputs whose texels the test writes before each frame; the pass
// itself records nothing.
class SvgfHostInputs : public RenderPass {
 public:
  static ParamSchema schema() { return {}; }
  void reflect(Reflection& r) const override {
    for (const HostChannel& c : kHostChannels)
      r.addOutput(c.name, "written by the test").format(c.format);
  }
  void execute(ExecuteContext&) override {}
};

// One frame of inputs: a plane facing the camera at depth 1 whose depth grows by 0.01 per
// pixel to the right, white albedos, no specular, no emission, no motion.
struct Inputs {
  uint32_t w, h;
  std::map<std::string, std::vector<float>> data;
  Inputs(uint32_t width, uint32_t height) : w(width), h(height) {
    for (const HostChannel& c : kHostChannels)
      data[c.name].assign(size_t(w) * h * channelCount(c.format), 0.0f);
    for (uint32_t y = 0; y < h; ++y) {
      for (uint32_t x = 0; x < w; ++x) {
        set("diffuseAlbedo", x, y, {1, 1, 1, 1});
        set("normW", x, y, {0, 0, 1, 0});
        set("linearZ", x, y, {1.0f + 0.01f * float(x), 0.01f});
      }
    }
  }
  void set(const std::string& name, uint32_t x, uint32_t y, std::initializer_list<float> v) {
    std::vector<float>& d = data.at(name);
    size_t channels = d.size() / (size_t(w) * h);
    std::copy(v.begin(), v.end(), d.begin() + (size_t(y) * w + x) * channels);
  }
  void fill(const std::string& name, std::initializer_list<float> v) {
    for (uint32_t y = 0; y < h; ++y)
      for (uint32_t x = 0; x < w; ++x) set(name, x, y, v);
  }
};

std::string syntheticGraph(const std::string& params) {
  std::string edges;
  for (const HostChannel& c : kHostChannels) {
    edges +=
        std::string(edges.empty() ? "" : ", ") + "[\"in." + c.name + "\", \"svgf." + c.name + "\"]";
  }
  std::string outputs = "\"svgf.color\", \"svgf.variance\"";
  for (const HostChannel& c : kHostChannels) outputs += std::string(", \"in.") + c.name + "\"";
  return R"({"passes": {"in": {"type": "SvgfHostInputs"}, "svgf": {"type": "SVGF", "params": )" +
         params + R"(}}, "edges": [)" + edges + R"(], "outputs": [)" + outputs + "]}";
}

bool allFinite(const std::vector<float>& v) {
  return std::all_of(v.begin(), v.end(), [](float x) { return std::isfinite(x); });
}

class Svgf : public GraphTest {
 protected:
  void SetUp() override {
    GraphTest::SetUp();
    registry.add<SvgfHostInputs>("SvgfHostInputs", "SVGF inputs written by the test");
  }
  std::unique_ptr<Graph> synthetic(uint32_t w, uint32_t h, const std::string& params = "{}") {
    return makeGraph(syntheticGraph(params), w, h, "svgf.json");
  }
  // Writes the inputs, runs one frame and returns svgf.color (rgba per pixel).
  std::vector<float> frame(Graph& graph, const Inputs& in) {
    for (const HostChannel& c : kHostChannels)
      writeTexture(device, graph.texture(std::string("in.") + c.name), in.data.at(c.name));
    graph.execute();
    return readTexture(device, graph.texture("svgf.color"));
  }
};

TEST_F(Svgf, ConstantInputStaysConstant) {
  constexpr uint32_t kSize = 64;
  Inputs in(kSize, kSize);
  in.fill("diffuseIllumination", {0.7f, 0.5f, 0.3f, 1.0f});
  in.fill("specularIllumination", {0.2f, 0.4f, 0.6f, 1.0f});
  in.fill("diffuseAlbedo", {0.75f, 0.5f, 1.0f, 1.0f});
  in.fill("specularAlbedo", {0.25f, 0.5f, 0.125f, 1.0f});
  in.fill("emissive", {0.125f, 0.0f, 0.25f, 1.0f});
  // A curved surface: normals vary smoothly, so the normal weights are not all 1.
  for (uint32_t y = 0; y < kSize; ++y) {
    for (uint32_t x = 0; x < kSize; ++x) {
      float a = 0.02f * (float(x) - 32.0f), b = 0.015f * (float(y) - 32.0f);
      in.set("normW", x, y, {std::sin(a), std::sin(b), std::cos(a) * std::cos(b), 0.0f});
    }
  }
  const float expected[3] = {0.75f * 0.7f + 0.25f * 0.2f + 0.125f, 0.5f * 0.5f + 0.5f * 0.4f,
                             1.0f * 0.3f + 0.125f * 0.6f + 0.25f};
  auto graph = synthetic(kSize, kSize);
  for (int f = 0; f < 6; ++f) {
    std::vector<float> out = frame(*graph, in);
    float worst = 0.0f;
    for (size_t i = 0; i < out.size(); i += 4) {
      for (int c = 0; c < 3; ++c) worst = std::max(worst, std::abs(out[i + c] - expected[c]));
    }
    EXPECT_LT(worst, 1e-4f) << "frame " << f;
  }
  // The variance of a constant is zero; the history grows by one per frame.
  std::vector<float> variance = readTexture(device, graph->texture("svgf.variance"));
  EXPECT_NEAR(variance[0], 0.0f, 1e-6f);
  EXPECT_NEAR(variance[1], 0.0f, 1e-6f);
  EXPECT_EQ(variance[2], 6.0f);
}

// One bright pixel on a flat, evenly lit plane: after the 5 à-trous iterations its light has
// spread as far as the dilated kernels reach (2 * (1 + 2 + 4 + 8 + 16) = 62 pixels, plus the
// variance estimate's 3), and no further. A step size that does not double (or a wrong
// iteration count) changes the footprint, even where the mean image barely moves.
TEST_F(Svgf, SingleBrightPixelSpreadsAsFarAsTheDilatedKernelsReach) {
  constexpr uint32_t kSize = 160, kCentre = 80;
  Inputs in(kSize, kSize);
  in.set("diffuseIllumination", kCentre, kCentre, {1000.0f, 1000.0f, 1000.0f, 1.0f});
  auto graph = synthetic(kSize, kSize, R"({"phiColor": 1e9, "iterations": 5})");
  std::vector<float> out = frame(*graph, in);
  auto at = [&](uint32_t x, uint32_t y) { return out[(size_t(y) * kSize + x) * 4]; };
  // The farthest lit pixel along the centre row and column, each way.
  auto reach = [&](int dx, int dy) {
    int r = 0;
    for (int d = 1; d < int(kCentre); ++d) {
      if (at(uint32_t(int(kCentre) + d * dx), uint32_t(int(kCentre) + d * dy)) > 0.0f) r = d;
    }
    return r;
  };
  for (auto [dx, dy] : {std::pair{1, 0}, {-1, 0}, {0, 1}, {0, -1}}) {
    int r = reach(dx, dy);
    EXPECT_GE(r, 62) << "direction " << dx << "," << dy;
    EXPECT_LE(r, 65) << "direction " << dx << "," << dy;
  }
  // Four iterations reach 30 + 3 pixels only.
  graph = synthetic(kSize, kSize, R"({"phiColor": 1e9, "iterations": 4})");
  out = frame(*graph, in);
  EXPECT_LE(reach(1, 0), 33);
  EXPECT_GE(reach(1, 0), 30);
}

// Left half lit (1), right half dark (0), with an edge in depth or normal between them. The
// luminance edge-stopping is switched off (huge phiColor), so only the geometric edge may
// keep the halves apart; without the edge the same image is blurred.
TEST_F(Svgf, DepthAndNormalStepEdgesAreNotBlurredAcross) {
  constexpr uint32_t kSize = 64;
  enum class Edge { None, Depth, Normal };
  auto run = [&](Edge edge) {
    Inputs in(kSize, kSize);
    for (uint32_t y = 0; y < kSize; ++y) {
      for (uint32_t x = 0; x < kSize; ++x) {
        bool left = x < kSize / 2;
        float v = left ? 1.0f : 0.0f;
        in.set("diffuseIllumination", x, y, {v, v, v, 1.0f});
        in.set("linearZ", x, y, {edge == Edge::Depth && !left ? 5.0f : 2.0f, 0.01f});
        if (edge == Edge::Normal && !left) in.set("normW", x, y, {1, 0, 0, 0});
      }
    }
    auto graph = synthetic(kSize, kSize, R"({"phiColor": 1e9})");
    std::vector<float> out;
    for (int f = 0; f < 3; ++f) out = frame(*graph, in);
    // The columns either side of the edge, in the middle row.
    size_t row = size_t(kSize / 2) * kSize;
    return std::pair{out[(row + kSize / 2 - 1) * 4], out[(row + kSize / 2) * 4]};
  };
  auto [noneLeft, noneRight] = run(Edge::None);
  EXPECT_LT(noneLeft, 0.9f) << "without an edge the filter blurs (the test is sensitive)";
  EXPECT_GT(noneRight, 0.1f);
  for (Edge edge : {Edge::Depth, Edge::Normal}) {
    auto [left, right] = run(edge);
    const char* name = edge == Edge::Depth ? "depth" : "normal";
    EXPECT_NEAR(left, 1.0f, 1e-3f) << name;
    EXPECT_NEAR(right, 0.0f, 1e-3f) << name;
  }
}

// A near square (depth 1, illumination 2) slides right over a far plane (depth 5,
// illumination 0.5) for a few frames, then stops. The pixels it uncovers must restart their
// history; nothing may turn non-finite, also with NaN and Inf in the input for a frame; and
// the image recovers to the exact values once motion stops.
TEST_F(Svgf, DisocclusionAndNonFiniteInputRecover) {
  constexpr uint32_t kSize = 64, kSquare = 16, kSpeed = 4;
  auto graph = synthetic(kSize, kSize);
  auto inputsAt = [&](uint32_t left, bool moving) {
    Inputs in(kSize, kSize);
    for (uint32_t y = 0; y < kSize; ++y) {
      for (uint32_t x = 0; x < kSize; ++x) {
        bool near = x >= left && x < left + kSquare && y >= 24 && y < 24 + kSquare;
        float v = near ? 2.0f : 0.5f;
        in.set("diffuseIllumination", x, y, {v, v, v, 1.0f});
        in.set("linearZ", x, y, {near ? 1.0f : 5.0f, 0.01f});
        // Previous minus current position, in UV units.
        if (near && moving) in.set("mvec", x, y, {-float(kSpeed) / kSize, 0.0f});
      }
    }
    return in;
  };
  uint32_t left = 8;
  for (int f = 0; f < 3; ++f) frame(*graph, inputsAt(left, false));
  for (int f = 0; f < 4; ++f) {
    left += kSpeed;
    std::vector<float> out = frame(*graph, inputsAt(left, true));
    ASSERT_TRUE(allFinite(out)) << "moving frame " << f;
    std::vector<float> variance = readTexture(device, graph->texture("svgf.variance"));
    ASSERT_TRUE(allFinite(variance));
    // The strip the square just left (two columns in, away from the box search) is new.
    size_t uncovered = size_t(30) * kSize + (left - 2);
    EXPECT_EQ(variance[uncovered * 4 + 2], 1.0f) << "history length where the square was";
    size_t onSquare = size_t(30) * kSize + (left + 8);
    EXPECT_GT(variance[onSquare * 4 + 2], 3.0f) << "the square's own history follows it";
  }

  Inputs broken = inputsAt(left, false);
  const float nan = std::nanf(""), inf = INFINITY;
  broken.set("diffuseIllumination", 4, 4, {nan, 0.5f, 0.5f, 1.0f});
  broken.set("diffuseIllumination", 50, 10, {inf, inf, inf, 1.0f});
  broken.set("specularIllumination", 20, 50, {0.0f, -inf, 0.0f, 1.0f});
  std::vector<float> out = frame(*graph, broken);
  ASSERT_TRUE(allFinite(out));
  std::vector<float> variance = readTexture(device, graph->texture("svgf.variance"));
  ASSERT_TRUE(allFinite(variance));
  EXPECT_EQ(variance[(size_t(4) * kSize + 4) * 4 + 2], 0.0f) << "non-finite input restarts";

  float worst = 0.0f;
  for (int f = 0; f < 12; ++f) out = frame(*graph, inputsAt(left, false));
  ASSERT_TRUE(allFinite(out));
  for (uint32_t y = 0; y < kSize; ++y) {
    for (uint32_t x = 0; x < kSize; ++x) {
      bool near = x >= left && x < left + kSquare && y >= 24 && y < 24 + kSquare;
      worst = std::max(worst, std::abs(out[(size_t(y) * kSize + x) * 4] - (near ? 2.0f : 0.5f)));
    }
  }
  EXPECT_LT(worst, 1e-3f) << "12 static frames after the motion and the bad input";
}

TEST_F(Svgf, ResetDropsHistory) {
  Inputs in(16, 16);
  in.fill("diffuseIllumination", {1, 1, 1, 1});
  auto graph = synthetic(16, 16);
  for (int f = 0; f < 3; ++f) frame(*graph, in);
  graph->reset();
  frame(*graph, in);
  std::vector<float> variance = readTexture(device, graph->texture("svgf.variance"));
  EXPECT_EQ(variance[2], 1.0f);
  if (device.timestampPeriodNs() > 0) {
    const PassTiming* svgf = nullptr;
    for (const PassTiming& t : graph->lastTimings()) {
      if (t.pass == "svgf") svgf = &t;
    }
    ASSERT_NE(svgf, nullptr);
    const std::vector<StageTiming>& stages = svgf->stages;
    ASSERT_EQ(stages.size(), 9u);  // pack, reproject, variance, 5 iterations, modulate
    EXPECT_EQ(stages[0].name, "pack");
    EXPECT_EQ(stages[3].name, "atrous0");
    EXPECT_EQ(stages.back().name, "modulate");
    double sum = 0;
    for (const StageTiming& s : stages) {
      EXPECT_GE(s.ms, 0.0);
      sum += s.ms;
    }
    EXPECT_LE(sum, svgf->ms + 1e-6);  // the stages lie within the pass
  }
}

// The Cornell box, static camera: relMSE against a 128-spp reference (another seed).
class SvgfScene : public GraphTest {
 protected:
  static constexpr uint32_t kSize = 64;
  std::vector<float> reference(GpuScene& scene) {
    GraphOptions options;
    options.width = options.height = kSize;
    options.scene = &scene;
    options.seed = 1234;
    Graph graph(device, registry, *shaders, GraphDesc::parse(graphJson(false, "{}"), "ref.json"),
                options);
    for (int f = 0; f < 128; ++f) graph.execute();
    return readTexture(device, graph.texture("accumulate.output"));
  }
  static std::string graphJson(bool svgf, const std::string& params) {
    std::string json = R"({"passes": {"gbuffer": {"type": "GBuffer"},
      "trace": {"type": "GuidedPathTrace", "params": {"maxBounces": 4}},)";
    json += svgf ? R"("svgf": {"type": "SVGF", "params": )" + params + "}"
                 : R"("accumulate": {"type": "Accumulate"})";
    json += R"(}, "edges": [["gbuffer.posW", "trace.posW"], ["gbuffer.normW", "trace.normW"],
      ["gbuffer.faceNormalW", "trace.faceNormalW"], ["gbuffer.baseColor", "trace.baseColor"],
      ["gbuffer.specRough", "trace.specRough"], ["gbuffer.emissive", "trace.emissive"], )";
    if (svgf) {
      json += R"(["trace.diffuseIllumination", "svgf.diffuseIllumination"],
        ["trace.specularIllumination", "svgf.specularIllumination"],
        ["trace.diffuseAlbedo", "svgf.diffuseAlbedo"],
        ["trace.specularAlbedo", "svgf.specularAlbedo"], ["gbuffer.emissive", "svgf.emissive"],
        ["gbuffer.normW", "svgf.normW"], ["gbuffer.linearZ", "svgf.linearZ"],
        ["gbuffer.mvec", "svgf.mvec"], ["gbuffer.posW", "svgf.posW"]],
        "outputs": ["svgf.color", "trace.color"]})";
    } else {
      json += R"(["trace.color", "accumulate.input"]], "outputs": ["accumulate.output"]})";
    }
    return json;
  }
  static double relMse(const std::vector<float>& test, const std::vector<float>& ref) {
    double sum = 0;
    for (size_t i = 0; i < ref.size(); i += 4) {
      for (size_t c = 0; c < 3; ++c) {
        double d = double(test[i + c]) - ref[i + c];
        sum += d * d / (double(ref[i + c]) * ref[i + c] + 0.01);
      }
    }
    return sum / double(ref.size() / 4 * 3);
  }
  // relMSE of svgf.color and of trace.color for each of `frames` frames.
  std::pair<std::vector<double>, std::vector<double>> errors(GpuScene& scene,
                                                             const std::vector<float>& ref,
                                                             const std::string& params,
                                                             int frames) {
    GraphOptions options;
    options.width = options.height = kSize;
    options.scene = &scene;
    Graph graph(device, registry, *shaders, GraphDesc::parse(graphJson(true, params), "svgf.json"),
                options);
    std::vector<double> filtered, raw;
    for (int f = 0; f < frames; ++f) {
      graph.execute();
      std::vector<float> color = readTexture(device, graph.texture("svgf.color"));
      EXPECT_TRUE(allFinite(color));
      filtered.push_back(relMse(color, ref));
      raw.push_back(relMse(readTexture(device, graph.texture("trace.color")), ref));
    }
    return {filtered, raw};
  }
};

double mean(const std::vector<double>& v, size_t from, size_t to) {
  double s = 0;
  for (size_t i = from; i < to; ++i) s += v[i];
  return s / double(to - from);
}

TEST_F(SvgfScene, CornellBoxErrorIsFarBelowOneSppAndFallsWithHistory) {
  GpuScene scene(device, std::make_shared<const Scene>(
                             loadScene(sourceDir() / "samples/scenes/cornell-box.scene.json")));
  std::vector<float> ref = reference(scene);
  constexpr int kFrames = 8;
  // The paper's parameters: far below the 1-spp error from the first frame on.
  auto [filtered, raw] = errors(scene, ref, "{}", kFrames);
  for (int f = 0; f < kFrames; ++f)
    EXPECT_LT(filtered[f], 0.2 * raw[f]) << "frame " << f << ": " << filtered[f];
  // Temporal accumulation alone: the error keeps falling as the history grows.
  auto [temporal, raw0] = errors(scene, ref, R"({"iterations": 0})", kFrames);
  for (int f = 1; f < kFrames; ++f)
    EXPECT_LT(temporal[f], temporal[f - 1]) << "temporal only, frame " << f;
  EXPECT_LT(temporal[kFrames - 1], 0.25 * raw0[kFrames - 1]);
  // A filter sized to this small image (2 iterations, 13 pixels): the error falls from the
  // first frame's spatial-only estimate as the history takes over, then holds.
  auto [small, raw2] = errors(scene, ref, R"({"iterations": 2})", kFrames);
  EXPECT_LT(mean(small, 4, kFrames), 0.85 * small[0]);
  EXPECT_LT(mean(small, 4, kFrames), 1.2 * mean(small, 1, 4));
}

TEST_F(Svgf, BenchFlickerSmoke) {
  cli::CommonOptions common;
  common.validate = true;
  common.device = "lavapipe";
  cli::FlickerOptions options;
  options.graphs = "pt_svgf,pg_svgf,no_such_graph";
  options.size = "32x32";
  options.frames = 4;
  options.referenceSpp = 4;
  options.referenceDir = tempDir("flicker-references").string();
  options.out = tempDir("flicker").string();
  options.plot = false;
  ASSERT_EQ(cli::benchFlicker(common, options), 0);
  std::ifstream md(std::filesystem::path(options.out) / "flicker.md");
  std::stringstream text;
  text << md.rdbuf();
  EXPECT_THAT(text.str(), ::testing::HasSubstr("| pt_svgf |"));
  EXPECT_THAT(text.str(), ::testing::HasSubstr("no_such_graph (cornell-box)"));
  EXPECT_THAT(text.str(), ::testing::HasSubstr("Skipped graphs"));
  std::ifstream csv(std::filesystem::path(options.out) / "flicker.csv");
  std::string line;
  int rows = 0;
  while (std::getline(csv, line)) rows += line.rfind("cornell-box,pt_svgf,", 0) == 0;
  EXPECT_EQ(rows, 4);
  std::ifstream stages(std::filesystem::path(options.out) / "flicker-stages.csv");
  std::stringstream stageText;
  stageText << stages.rdbuf();
  if (sharedDevice().timestampPeriodNs() > 0) {
    EXPECT_THAT(stageText.str(), ::testing::HasSubstr("pt_svgf,atrous4,"));
  }
}

}  // namespace
}  // namespace guidegraph::test
