// Guided path tracing stays unbiased where the lobe is in use: a diffuse plane under a uniform
// sky (a non-delta light, so next-event estimation and the guided first bounce both reach
// it), with a trained, concentrated lobe given a high pi. Their MIS weights must use the
// densities the samples were actually drawn with (the light's and the guided mixture's);
// weighing NEE against the BRDF's pdf instead loses much of the light wherever the mixture
// samples less than the BRDF would. The mean must be albedo times sky.
#include <cmath>
#include <cstring>

#include "guidegraph/gpu_scene.h"
#include "guidegraph/resource.h"
#include "test_common.h"

namespace guidegraph::test {
namespace {

Scene uniformSkyPlane(float albedo, float sky) {
  Scene s;
  s.sourcePath = "plane";
  Material m;
  m.name = "lambert";
  m.baseColorFactor = glm::vec4(albedo, albedo, albedo, 1.0f);
  m.metallicFactor = 0.0f;
  m.roughnessFactor = 1.0f;
  m.specularFactor = 0.0f;
  s.materials.push_back(m);
  glm::vec3 n(0, 1, 0);
  auto add = [&](glm::vec3 a, glm::vec3 b, glm::vec3 c) {
    uint32_t base = uint32_t(s.vertices.size());
    for (glm::vec3 p : {a, b, c}) {
      Vertex v;
      v.position = p;
      v.normal = n;
      s.vertices.push_back(v);
      s.bounds.extend(p);
    }
    s.indices.insert(s.indices.end(), {base, base + 1, base + 2});
    s.triangleMaterials.push_back(0);
  };
  add({-10, 0, -10}, {-10, 0, 10}, {10, 0, 10});
  add({-10, 0, -10}, {10, 0, 10}, {10, 0, -10});
  s.camera.position = {0.0f, 3.0f, 0.01f};
  s.camera.target = {0.0f, 0.0f, 0.0f};
  s.camera.verticalFovDegrees = 40.0f;
  EnvironmentMap env;
  env.path = "uniform";
  env.width = 16;
  env.height = 8;
  env.rgb.assign(size_t(16) * 8 * 3, sky);
  s.environment = env;
  return s;
}

// The guiding state the tracer reads, written by the test: one lobe per pixel.
class LobeInputs : public RenderPass {
 public:
  static ParamSchema schema() { return {}; }
  void reflect(Reflection& r) const override {
    r.addOutput("moments", "").format(Format::RGBA32F);
    r.addOutput("state", "").format(Format::RGBA32F);
  }
  void execute(ExecuteContext&) override {}
};

const char* kGraph = R"({
  "passes": {
    "gbuffer": { "type": "GBuffer" },
    "lobes": { "type": "LobeInputs" },
    "trace": { "type": "GuidedPathTrace", "params": { "guiding": true, "maxBounces": 1 } },
    "accumulate": { "type": "Accumulate" }
  },
  "edges": [
    ["gbuffer.posW", "trace.posW"], ["gbuffer.normW", "trace.normW"],
    ["gbuffer.faceNormalW", "trace.faceNormalW"], ["gbuffer.baseColor", "trace.baseColor"],
    ["gbuffer.specRough", "trace.specRough"], ["gbuffer.emissive", "trace.emissive"],
    ["lobes.moments", "trace.mixtureMoments"], ["lobes.state", "trace.mixtureState"],
    ["trace.color", "accumulate.input"]
  ],
  "outputs": ["accumulate.output", "lobes.moments", "lobes.state", "gbuffer.posW",
              "gbuffer.normW"]
})";

class GuidedBias : public GraphTest {
 protected:
  static constexpr uint32_t kSize = 24;
  void SetUp() override {
    GraphTest::SetUp();
    registry.add<LobeInputs>("LobeInputs", "guiding state written by the test");
  }
  // Mean radiance over the image with every pixel's lobe at `mean` (square coordinates),
  // variance `variance`, weight `pi`.
  std::unique_ptr<Graph> guided(GpuScene& scene, float mx, float my, float variance, float pi) {
    GraphOptions options;
    options.width = options.height = kSize;
    options.scene = &scene;
    options.seed = 9;
    auto graph = std::make_unique<Graph>(device, registry, *shaders,
                                         GraphDesc::parse(kGraph, "guided.json"), options);
    std::vector<float> moments, state;
    for (uint32_t i = 0; i < kSize * kSize; ++i) {
      moments.insert(moments.end(), {mx, my, variance + mx * mx, variance + my * my});
      state.insert(state.end(), {mx * my, pi, 5.0f, 1.0f});  // k = 5: trained
    }
    writeTexture(device, graph->texture("lobes.moments"), moments);
    writeTexture(device, graph->texture("lobes.state"), state);
    return graph;
  }
  double meanWith(GpuScene& scene, float mx, float my, float variance, float pi) {
    constexpr uint32_t kFrames = 96;
    auto graph = guided(scene, mx, my, variance, pi);
    for (uint32_t f = 0; f < kFrames; ++f) graph->execute();
    std::vector<float> image = readTexture(device, graph->texture("accumulate.output"));
    double sum = 0.0;
    for (size_t i = 0; i < image.size(); i += 4) sum += image[i];
    return sum / double(kSize * kSize);
  }
};

TEST_F(GuidedBias, TrainedLobeWithHighPiUnderANonDeltaLightKeepsTheMean) {
  constexpr float kAlbedo = 0.5f, kSky = 2.0f;
  GpuScene scene(device, std::make_shared<const Scene>(uniformSkyPlane(kAlbedo, kSky)));
  const double expected = kAlbedo * kSky;
  // Concentrated lobes with pi 0.9 at the normal, off to a side, and near the horizon.
  for (auto [mx, my] : {std::pair{0.5f, 0.5f}, {0.75f, 0.4f}, {0.15f, 0.85f}}) {
    double mean = meanWith(scene, mx, my, 2e-3f, 0.9f);
    EXPECT_NEAR(mean, expected, 0.02 * expected)
        << "lobe at (" << mx << ", " << my << "): mean " << mean << ", albedo x sky " << expected;
  }
}

// The VPL contract MixtureTrain relies on (common/vpl.glsl): positionPdf.w is the BRDF's
// solid-angle pdf of the direction at x, whatever generated it, and normalPdf.w the pdf it
// was drawn with (the guided mixture's here, so the two differ). On a Lambert plane under the
// sky every VPL escapes, its direction is positionPdf.xyz and the BRDF's pdf is cos / pi.
TEST_F(GuidedBias, VplPdfsAreTheBrdfsAndTheSamplingDensities) {
  GpuScene scene(device, std::make_shared<const Scene>(uniformSkyPlane(0.5f, 2.0f)));
  auto graph = guided(scene, 0.6f, 0.45f, 2e-3f, 0.9f);
  int brdfSampled = 0, guidedSampled = 0;
  for (int frame = 0; frame < 4; ++frame) {
    graph->execute();
    Buffer& vpl = graph->buffer("trace.vpl");
    ASSERT_EQ(vpl.size, uint64_t(kSize) * kSize * 48u);
    HostBuffer staging(device, vpl.size);
    device.submitAndWait([&](VkCommandBuffer cmd) {
      transitionBuffer(cmd, vpl, transferSource());
      VkBufferCopy region{0, 0, vpl.size};
      vkCmdCopyBuffer(cmd, vpl.buffer, staging.buffer().buffer, 1, &region);
      transitionBuffer(
          cmd, staging.buffer(),
          {VK_IMAGE_LAYOUT_UNDEFINED, VK_PIPELINE_STAGE_2_HOST_BIT, VK_ACCESS_2_HOST_READ_BIT});
    });
    const float* v = static_cast<const float*>(staging.data());
    for (uint32_t i = 0; i < kSize * kSize; ++i) {
      const float* p = v + size_t(i) * 12;
      uint32_t flags;
      std::memcpy(&flags, &p[7], sizeof flags);
      if (!(flags & 1u)) continue;  // VPL_VALID
      ASSERT_TRUE(flags & 4u) << "every VPL escapes to the sky here";
      glm::vec3 direction = glm::normalize(glm::vec3(p[0], p[1], p[2]));
      float brdfPdf = std::max(direction.y, 0.0f) / 3.14159265f;
      EXPECT_NEAR(p[3], brdfPdf, 1e-3f + 1e-3f * brdfPdf) << "VPL " << i << ": positionPdf.w";
      bool fromBrdf = (flags & 2u) != 0u;  // VPL_BRDF_SAMPLED
      (fromBrdf ? brdfSampled : guidedSampled) += 1;
      // Drawn from the mixture: (1 - pi) BRDF + pi lobe, so never the BRDF's pdf alone.
      EXPECT_GT(std::abs(p[11] - brdfPdf), 1e-3f * brdfPdf) << "VPL " << i << ": normalPdf.w";
      if (testing::Test::HasFailure()) return;
    }
  }
  EXPECT_GT(brdfSampled, 50) << "BRDF-sampled VPLs under the guided strategy";
  EXPECT_GT(guidedSampled, 500);
}

}  // namespace
}  // namespace guidegraph::test
