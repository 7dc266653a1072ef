// Glass in the path tracer, on a glTF written by the test (KHR_materials_transmission, _ior,
// _volume): a white floor under an area light with a slab between them. A glass slab lets the
// light through where an opaque one casts a shadow, absorbing glass dims it, rough glass (reached
// by next-event estimation through its transmission) matches too, and the guided first bounce
// (whose paths pass through the glass) keeps the unguided mean. Every pixel stays finite,
// including those that see the glass first.
#include <cmath>
#include <cstring>
#include <fstream>
#include <iterator>

#include "guidegraph/gpu_scene.h"
#include "guidegraph/resource.h"
#include "scene/test_util.h"
#include "test_common.h"

namespace guidegraph::test {
namespace {

using nlohmann::json;

enum class Slab { None, Glass, RoughGlass, AbsorbingGlass, Opaque };

// An axis-aligned box with outward faces (flat normals): 24 vertices, 12 triangles.
void addBox(GltfBuilder& b, glm::vec3 lo, glm::vec3 hi, int material) {
  std::vector<float> positions, normals;
  std::vector<uint16_t> indices;
  for (int axis = 0; axis < 3; ++axis) {
    for (int side = 0; side < 2; ++side) {
      glm::vec3 n(0.0f);
      n[axis] = side ? 1.0f : -1.0f;
      int u = (axis + 1) % 3, v = (axis + 2) % 3;
      uint16_t base = uint16_t(positions.size() / 3);
      for (int corner = 0; corner < 4; ++corner) {
        glm::vec3 p;
        p[axis] = side ? hi[axis] : lo[axis];
        p[u] = (corner == 1 || corner == 2) ? hi[u] : lo[u];
        p[v] = corner >= 2 ? hi[v] : lo[v];
        positions.insert(positions.end(), {p.x, p.y, p.z});
        normals.insert(normals.end(), {n.x, n.y, n.z});
      }
      // (u, v) corners 0 1 2 3 go counter-clockwise seen from +axis; flip for the -axis face.
      if (side)
        indices.insert(indices.end(), {base, uint16_t(base + 1), uint16_t(base + 2), base,
                                       uint16_t(base + 2), uint16_t(base + 3)});
      else
        indices.insert(indices.end(), {base, uint16_t(base + 2), uint16_t(base + 1), base,
                                       uint16_t(base + 3), uint16_t(base + 2)});
    }
  }
  int pos = b.addFloats(positions, "VEC3");
  int nrm = b.addFloats(normals, "VEC3");
  int idx = b.addIndicesU16(indices);
  b.doc()["meshes"].push_back({{"primitives",
                                {{{"attributes", {{"POSITION", pos}, {"NORMAL", nrm}}},
                                  {"indices", idx},
                                  {"material", material}}}}});
  b.addNode({{"mesh", int(b.doc()["meshes"].size()) - 1}});
}

// A quad at height y facing up (or down), counter-clockwise seen from the side it faces.
void addQuad(GltfBuilder& b, float y, float half, bool facingUp, int material) {
  std::vector<float> positions = {-half, y, half, half, y, half, half, y, -half, -half, y, -half};
  float ny = facingUp ? 1.0f : -1.0f;
  std::vector<float> normals = {0, ny, 0, 0, ny, 0, 0, ny, 0, 0, ny, 0};
  std::vector<uint16_t> indices =
      facingUp ? std::vector<uint16_t>{0, 1, 2, 0, 2, 3} : std::vector<uint16_t>{0, 2, 1, 0, 3, 2};
  int pos = b.addFloats(positions, "VEC3");
  int nrm = b.addFloats(normals, "VEC3");
  int idx = b.addIndicesU16(indices);
  b.doc()["meshes"].push_back({{"primitives",
                                {{{"attributes", {{"POSITION", pos}, {"NORMAL", nrm}}},
                                  {"indices", idx},
                                  {"material", material}}}}});
  b.addNode({{"mesh", int(b.doc()["meshes"].size()) - 1}});
}

// Floor (y = 0, white Lambert), a 1.6 x 1.6 emitter at y = 2 facing down, and between them the
// slab: y in [1, 1.06], 2.4 x 2.4.
std::filesystem::path writeSlabScene(const std::filesystem::path& dir, Slab slab) {
  GltfBuilder b;
  json& doc = b.doc();
  doc["extensionsUsed"] = {"KHR_materials_transmission", "KHR_materials_ior",
                           "KHR_materials_volume", "KHR_materials_emissive_strength",
                           "KHR_materials_specular"};
  doc["meshes"] = json::array();
  json glass = {{"name", "glass"},
                {"pbrMetallicRoughness",
                 {{"baseColorFactor", {1, 1, 1, 1}},
                  {"metallicFactor", 0.0},
                  {"roughnessFactor", slab == Slab::RoughGlass ? 0.3 : 0.0}}},
                {"extensions",
                 {{"KHR_materials_transmission", {{"transmissionFactor", 1.0}}},
                  {"KHR_materials_ior", {{"ior", 1.5}}}}}};
  if (slab == Slab::AbsorbingGlass) {
    glass["extensions"]["KHR_materials_volume"] = {{"thicknessFactor", 0.06},
                                                   {"attenuationDistance", 0.06},
                                                   {"attenuationColor", {0.5, 0.5, 0.5}}};
  }
  if (slab == Slab::Opaque) glass["extensions"].erase("KHR_materials_transmission");
  doc["materials"] = {
      {{"name", "floor"},
       {"pbrMetallicRoughness",
        {{"baseColorFactor", {0.8, 0.8, 0.8, 1}},
         {"metallicFactor", 0.0},
         {"roughnessFactor", 1.0}}},
       {"extensions", {{"KHR_materials_specular", {{"specularFactor", 0.0}}}}}},
      {{"name", "light"},
       {"pbrMetallicRoughness", {{"baseColorFactor", {0, 0, 0, 1}}, {"metallicFactor", 0.0}}},
       {"emissiveFactor", {1, 1, 1}},
       {"extensions", {{"KHR_materials_emissive_strength", {{"emissiveStrength", 10.0}}}}}},
      glass};
  addQuad(b, 0.0f, 10.0f, true, 0);
  addQuad(b, 2.0f, 0.8f, false, 1);
  if (slab != Slab::None) addBox(b, {-1.2f, 1.0f, -1.2f}, {1.2f, 1.06f, 1.2f}, 2);
  std::filesystem::path file = dir / "slab.gltf";
  writeFile(file, b.str());
  return file;
}

std::shared_ptr<const Scene> slabScene(Slab slab) {
  TempDir dir;
  Scene s = loadScene(writeSlabScene(dir.path(), slab));
  // Below the slab, looking down at the floor under it; the slab's underside is in view.
  s.camera.position = {0.0f, 0.7f, 1.6f};
  s.camera.target = {0.0f, 0.0f, -0.1f};
  s.camera.verticalFovDegrees = 60.0f;
  return std::make_shared<const Scene>(std::move(s));
}

// The guiding state the tracer reads, written by the test: one lobe per pixel. Its outputs
// must be marked graph outputs: a transient texture's memory is shared with others within
// each frame, so what the test wrote would be gone after the first pass that reuses it.
class GlassLobeInputs : public RenderPass {
 public:
  static ParamSchema schema() { return {}; }
  void reflect(Reflection& r) const override {
    r.addOutput("moments", "").format(Format::RGBA32F);
    r.addOutput("state", "").format(Format::RGBA32F);
  }
  void execute(ExecuteContext&) override {}
};

std::string graphJson(bool guided) {
  std::string trace = guided ? R"({ "guiding": true, "maxBounces": 8 })" : R"({ "maxBounces": 8 })";
  std::string lobes = guided ? R"("lobes": { "type": "GlassLobeInputs" },)" : "";
  std::string lobeEdges =
      guided
          ? R"(["lobes.moments", "trace.mixtureMoments"], ["lobes.state", "trace.mixtureState"],)"
          : "";
  return R"({ "passes": { "gbuffer": { "type": "GBuffer" }, )" + lobes +
         R"( "trace": { "type": "GuidedPathTrace", "params": )" + trace + R"( },
    "accumulate": { "type": "Accumulate" } },
  "edges": [
    ["gbuffer.posW", "trace.posW"], ["gbuffer.normW", "trace.normW"],
    ["gbuffer.faceNormalW", "trace.faceNormalW"], ["gbuffer.baseColor", "trace.baseColor"],
    ["gbuffer.specRough", "trace.specRough"], ["gbuffer.emissive", "trace.emissive"], )" +
         lobeEdges + R"(
    ["trace.color", "accumulate.input"] ],
  "outputs": ["accumulate.output", "gbuffer.posW", "gbuffer.specRough")" +
         std::string(guided ? R"(, "lobes.moments", "lobes.state")" : "") + R"(] })";
}

class GlassRender : public GraphTest {
 protected:
  static constexpr uint32_t kSize = 40;
  void SetUp() override {
    GraphTest::SetUp();
    registry.add<GlassLobeInputs>("GlassLobeInputs", "guiding state written by the test");
  }

  struct Result {
    double floorUnderSlab = 0.0;  // mean luminance of floor pixels with |x|, |z| < 0.5
    size_t floorPixels = 0;
    size_t glassPixels = 0;  // pixels whose first hit transmits
    bool finite = true;
    bool lobesKept = false;  // guided: the test's lobes were the trace's input in every frame
  };

  // With `pi` > 0, every pixel's lobe points along its normal (up, at the light) with that pi.
  Result render(Slab slab, uint32_t frames, float pi = 0.0f, uint32_t seed = 3) {
    GpuScene scene(device, slabScene(slab));
    GraphOptions options;
    options.width = options.height = kSize;
    options.scene = &scene;
    options.seed = seed;
    Graph graph(device, registry, *shaders, GraphDesc::parse(graphJson(pi > 0.0f), "glass.json"),
                options);
    std::vector<float> moments, state;
    if (pi > 0.0f) {
      const float mx = 0.5f, my = 0.5f, variance = 0.01f;
      for (uint32_t i = 0; i < kSize * kSize; ++i) {
        moments.insert(moments.end(), {mx, my, variance + mx * mx, variance + my * my});
        state.insert(state.end(), {mx * my, pi, 5.0f, 1.0f});  // k = 5: trained
      }
      writeTexture(device, graph.texture("lobes.moments"), moments);
      writeTexture(device, graph.texture("lobes.state"), state);
    }
    for (uint32_t f = 0; f < frames; ++f) graph.execute();
    Result r;
    // Still there after the frames, or the guided render was not guided.
    if (pi > 0.0f) r.lobesKept = readTexture(device, graph.texture("lobes.state")) == state;
    std::vector<float> image = readTexture(device, graph.texture("accumulate.output"));
    std::vector<float> posW = readTexture(device, graph.texture("gbuffer.posW"));
    std::vector<float> specRough = readTexture(device, graph.texture("gbuffer.specRough"));
    for (size_t i = 0; i < image.size() / 4; ++i) {
      const float* c = &image[4 * i];
      r.finite = r.finite && std::isfinite(c[0]) && std::isfinite(c[1]) && std::isfinite(c[2]);
      if (specRough[4 * i + 2] > 0.0f) ++r.glassPixels;
      const float* p = &posW[4 * i];
      if (p[3] == 0.0f || std::abs(p[1]) > 1e-3f || std::abs(p[0]) > 0.5f || std::abs(p[2]) > 0.5f)
        continue;
      r.floorUnderSlab += luminance(glm::vec3(c[0], c[1], c[2]));
      ++r.floorPixels;
    }
    if (r.floorPixels) r.floorUnderSlab /= double(r.floorPixels);
    return r;
  }
};

TEST_F(GlassRender, GlassLetsTheLightThroughWhereAnOpaqueSlabShadows) {
  constexpr uint32_t kFrames = 64;
  Result open = render(Slab::None, kFrames);
  Result glass = render(Slab::Glass, kFrames);
  Result opaque = render(Slab::Opaque, kFrames);
  Result absorbing = render(Slab::AbsorbingGlass, kFrames);
  std::printf(
      "  floor under the slab: none %.4f glass %.4f absorbing %.4f opaque %.4f "
      "(%zu floor pixels, %zu glass pixels)\n",
      open.floorUnderSlab, glass.floorUnderSlab, absorbing.floorUnderSlab, opaque.floorUnderSlab,
      glass.floorPixels, glass.glassPixels);
  for (const Result* r : {&open, &glass, &opaque, &absorbing}) {
    EXPECT_TRUE(r->finite);
    EXPECT_GT(r->floorPixels, 50u);
  }
  EXPECT_GT(glass.glassPixels, 20u) << "the slab's underside should be in view";
  EXPECT_EQ(opaque.glassPixels, 0u);
  ASSERT_GT(open.floorUnderSlab, 0.0);
  // Two interfaces pass 92% of the direct light (at the slants the light comes in at too); the
  // slab's underside mirrors the lit floor back (+3%) and its edges guide light in by total
  // internal reflection (+3%), which the open floor lacks: 1.01 at 512 frames.
  double glassRatio = glass.floorUnderSlab / open.floorUnderSlab;
  EXPECT_GT(glassRatio, 0.85);
  EXPECT_LT(glassRatio, 1.08);
  // The opaque slab leaves only light bounced off the floor and back off its underside.
  EXPECT_LT(opaque.floorUnderSlab / open.floorUnderSlab, 0.35);
  // Half is absorbed along the slab's thickness at normal incidence, more on slanted paths.
  double absorbed = absorbing.floorUnderSlab / glass.floorUnderSlab;
  EXPECT_GT(absorbed, 0.3);
  EXPECT_LT(absorbed, 0.6);
}

// Rough glass is reached both by BSDF sampling and, through its transmission lobe, by
// next-event estimation; their MIS keeps the light that smooth glass passes, slightly spread.
TEST_F(GlassRender, RoughGlassPassesAboutAsMuchAsSmoothGlass) {
  constexpr uint32_t kFrames = 64;
  Result smooth = render(Slab::Glass, kFrames);
  Result rough = render(Slab::RoughGlass, kFrames);
  std::printf("  floor under the slab: smooth %.4f rough %.4f\n", smooth.floorUnderSlab,
              rough.floorUnderSlab);
  EXPECT_TRUE(rough.finite);
  EXPECT_NEAR(rough.floorUnderSlab, smooth.floorUnderSlab, 0.12 * smooth.floorUnderSlab);
}

// Guided first bounces at the floor send their paths through the glass to the light; the
// mean must stay the unguided one (glass pixels themselves are never guided).
TEST_F(GlassRender, GuidedRenderThroughGlassKeepsTheUnguidedMean) {
  constexpr uint32_t kFrames = 96;
  for (Slab slab : {Slab::Glass, Slab::RoughGlass}) {
    Result unguided = render(slab, kFrames, 0.0f, 11);
    Result guided = render(slab, kFrames, 0.7f, 12);
    std::printf("  %s: unguided %.4f guided %.4f\n", slab == Slab::Glass ? "smooth" : "rough",
                unguided.floorUnderSlab, guided.floorUnderSlab);
    EXPECT_TRUE(guided.finite);
    EXPECT_TRUE(guided.lobesKept);
    EXPECT_NEAR(guided.floorUnderSlab, unguided.floorUnderSlab, 0.05 * unguided.floorUnderSlab);
  }
}

}  // namespace
}  // namespace guidegraph::test

namespace guidegraph::test {
namespace {

// graphs/pg.json (G-buffer, reprojection, guided trace, MixtureTrain) on the slab: every pixel
// stays finite while the mixture trains, and no pixel whose first hit is glass writes a VPL,
// so the square's lobes never learn a direction through glass.
TEST_F(GlassRender, TrainedGuidingStaysFiniteAndGlassWritesNoVpl) {
  std::ifstream file(sourceDir() / "graphs" / "pg.json");
  json pg = json::parse(file);
  pg["outputs"].push_back("gbuffer.specRough");
  GpuScene scene(device, slabScene(Slab::Glass));
  GraphOptions options;
  options.width = options.height = kSize;
  options.scene = &scene;
  options.seed = 4;
  Graph graph(device, registry, *shaders, GraphDesc::parse(pg.dump(), "pg.json"), options);
  size_t glassPixels = 0, validVpls = 0;
  for (int frame = 0; frame < 24; ++frame) {
    graph.execute();
    if (frame % 8 != 7) continue;
    std::vector<float> color = readTexture(device, graph.texture("trace.color"));
    for (float c : color) ASSERT_TRUE(std::isfinite(c)) << "frame " << frame;
    std::vector<float> specRough = readTexture(device, graph.texture("gbuffer.specRough"));
    std::vector<float> vpl = readBuffer<float>(device, graph.buffer("trace.vpl"));
    ASSERT_EQ(vpl.size(), size_t(kSize) * kSize * 12);
    for (size_t i = 0; i < size_t(kSize) * kSize; ++i) {
      uint32_t flags;
      std::memcpy(&flags, &vpl[12 * i + 7], sizeof flags);
      if (specRough[4 * i + 2] > 0.0f) {
        ++glassPixels;
        EXPECT_EQ(flags, 0u) << "pixel " << i << " sees glass first but wrote a VPL";
      } else if (flags & 1u) {
        ++validVpls;
      }
    }
  }
  EXPECT_GT(glassPixels, 30u);
  EXPECT_GT(validVpls, 1000u);
}

// MixtureTrain keeps no lobes where the first hit is glass, in the tiles that train and in
// those that amortised training skips this frame (train.interval 2): given trained lobes
// everywhere, every glass pixel leaves with the initial state, and the other pixels of a
// skipped tile with the lobes they came with.
TEST_F(GlassRender, GlassKeepsNoLobesInTrainedAndSkippedTiles) {
  GpuScene scene(device, slabScene(Slab::Glass));
  GraphOptions options;
  options.width = options.height = kSize;
  options.scene = &scene;
  GraphDesc desc = GraphDesc::parse(R"({ "passes": {
      "gbuffer": { "type": "GBuffer" }, "lobes": { "type": "GlassLobeInputs" },
      "trace": { "type": "GuidedPathTrace", "params": { "guiding": true } },
      "train": { "type": "MixtureTrain", "params": { "interval": 2 } } },
    "edges": [
      ["gbuffer.posW", "trace.posW"], ["gbuffer.normW", "trace.normW"],
      ["gbuffer.faceNormalW", "trace.faceNormalW"], ["gbuffer.baseColor", "trace.baseColor"],
      ["gbuffer.specRough", "trace.specRough"], ["gbuffer.emissive", "trace.emissive"],
      ["lobes.moments", "trace.mixtureMoments"], ["lobes.state", "trace.mixtureState"],
      ["gbuffer.posW", "train.posW"], ["gbuffer.normW", "train.normW"],
      ["gbuffer.baseColor", "train.baseColor"], ["gbuffer.specRough", "train.specRough"],
      ["lobes.moments", "train.moments"], ["lobes.state", "train.state"],
      ["trace.vpl", "train.vpl"] ],
    "outputs": ["train.mixtureMoments", "train.mixtureState", "gbuffer.specRough",
                "lobes.moments", "lobes.state"] })",
                                    "glass-train.json");
  Graph graph(device, registry, *shaders, desc, options);
  const glm::vec4 trainedMoments(0.4f, 0.6f, 0.01f + 0.16f, 0.01f + 0.36f);
  const glm::vec4 trainedState(0.24f, 0.3f, 5.0f, 1.0f);
  std::vector<float> moments, state;
  for (uint32_t i = 0; i < kSize * kSize; ++i) {
    moments.insert(moments.end(),
                   {trainedMoments.x, trainedMoments.y, trainedMoments.z, trainedMoments.w});
    state.insert(state.end(), {trainedState.x, trainedState.y, trainedState.z, trainedState.w});
  }
  writeTexture(device, graph.texture("lobes.moments"), moments);
  writeTexture(device, graph.texture("lobes.state"), state);
  graph.execute();  // frame 0: tiles with (x + 3 y) even train, the others pass their lobes on
  std::vector<float> outMoments = readTexture(device, graph.texture("train.mixtureMoments"));
  std::vector<float> outState = readTexture(device, graph.texture("train.mixtureState"));
  std::vector<float> specRough = readTexture(device, graph.texture("gbuffer.specRough"));
  const glm::vec4 initialMoments(0.5f, 0.5f, 0.25f + 1.0f / 12.0f, 0.25f + 1.0f / 12.0f);
  const glm::vec4 initialState(0.25f, 0.05f, 0.0f, 0.0f);
  auto at = [](const std::vector<float>& v, size_t i) {
    return glm::vec4(v[4 * i], v[4 * i + 1], v[4 * i + 2], v[4 * i + 3]);
  };
  size_t glassInSkipped = 0, glassInTrained = 0, keptInSkipped = 0;
  for (uint32_t y = 0; y < kSize; ++y) {
    for (uint32_t x = 0; x < kSize; ++x) {
      size_t i = size_t(y) * kSize + x;
      bool skipped = ((x / 8) + 3 * (y / 8)) % 2 != 0;
      if (specRough[4 * i + 2] > 0.0f) {
        (skipped ? glassInSkipped : glassInTrained)++;
        EXPECT_EQ(at(outMoments, i), initialMoments) << "glass pixel " << x << "," << y;
        EXPECT_EQ(at(outState, i), initialState) << "glass pixel " << x << "," << y;
      } else if (skipped) {
        ++keptInSkipped;
        EXPECT_EQ(at(outMoments, i), trainedMoments) << "pixel " << x << "," << y;
        EXPECT_EQ(at(outState, i), trainedState) << "pixel " << x << "," << y;
      }
    }
  }
  EXPECT_GT(glassInSkipped, 10u);
  EXPECT_GT(glassInTrained, 10u);
  EXPECT_GT(keptInSkipped, 100u);
}

}  // namespace
}  // namespace guidegraph::test
