// MixtureUpdate (Reproject and MixtureTrain fused before the trace) against the two passes it
// replaces. On a static camera without jitter reprojection is the identity, so the fused pass
// at frame t + 1 (last frame's VPLs) computes exactly what MixtureTrain computed after frame
// t's trace: the same state bit for bit, one frame later, and so the same traced frames,
// whatever the training schedule.
#include "guidegraph/gpu_scene.h"
#include "guidegraph/resource.h"
#include "test_common.h"

namespace guidegraph::test {
namespace {

const char* kGBufferEdges = R"(
    ["gbuffer.posW", "trace.posW"], ["gbuffer.normW", "trace.normW"],
    ["gbuffer.faceNormalW", "trace.faceNormalW"], ["gbuffer.baseColor", "trace.baseColor"],
    ["gbuffer.specRough", "trace.specRough"], ["gbuffer.emissive", "trace.emissive"],)";

std::string separateGraph(const std::string& trainParams) {
  return R"({"passes": {
    "gbuffer": { "type": "GBuffer", "params": { "jitter": false } },
    "reproject": { "type": "Reproject" },
    "trace": { "type": "GuidedPathTrace", "params": { "guiding": true, "maxBounces": 2 } },
    "train": { "type": "MixtureTrain", "params": )" +
         trainParams + R"( } },
  "edges": [)" +
         kGBufferEdges +
         R"(
    ["gbuffer.mvec", "reproject.mvec"], ["gbuffer.posW", "reproject.posW"],
    ["gbuffer.normW", "reproject.normW"], ["gbuffer.specRough", "reproject.specRough"],
    ["reproject.moments", "trace.mixtureMoments"], ["reproject.state", "trace.mixtureState"],
    ["gbuffer.posW", "train.posW"], ["gbuffer.normW", "train.normW"],
    ["gbuffer.baseColor", "train.baseColor"], ["gbuffer.specRough", "train.specRough"],
    ["reproject.moments", "train.moments"], ["reproject.state", "train.state"],
    ["trace.vpl", "train.vpl"]],
  "history": [["train.mixtureMoments", "reproject.prevMoments"],
    ["train.mixtureState", "reproject.prevState"], ["gbuffer.posW", "reproject.prevPosW"],
    ["gbuffer.normW", "reproject.prevNormW"]],
  "outputs": ["trace.color", "train.mixtureMoments", "train.mixtureState"]})";
}

std::string fusedGraph(const std::string& trainParams) {
  return R"({"passes": {
    "gbuffer": { "type": "GBuffer", "params": { "jitter": false } },
    "update": { "type": "MixtureUpdate", "params": )" +
         trainParams + R"( },
    "trace": { "type": "GuidedPathTrace", "params": { "guiding": true, "maxBounces": 2 } } },
  "edges": [)" +
         kGBufferEdges +
         R"(
    ["gbuffer.mvec", "update.mvec"], ["gbuffer.posW", "update.posW"],
    ["gbuffer.normW", "update.normW"], ["gbuffer.baseColor", "update.baseColor"],
    ["gbuffer.specRough", "update.specRough"],
    ["update.mixtureMoments", "trace.mixtureMoments"], ["update.mixtureState", "trace.mixtureState"]],
  "history": [["update.mixtureMoments", "update.prevMoments"], ["update.mixtureState", "update.prevState"],
    ["gbuffer.posW", "update.prevPosW"], ["gbuffer.normW", "update.prevNormW"],
    ["trace.vpl", "update.prevVpl"]],
  "outputs": ["trace.color", "update.mixtureMoments", "update.mixtureState"]})";
}

class MixtureUpdatePass : public GraphTest {
 protected:
  std::unique_ptr<Graph> build(GpuScene& scene, const std::string& json, const std::string& file) {
    GraphOptions options;
    options.width = 27;  // tiles overhang the image: windows of edge pixels leave it
    options.height = 21;
    options.scene = &scene;
    options.seed = 3;
    return std::make_unique<Graph>(device, registry, *shaders, GraphDesc::parse(json, file),
                                   options);
  }
};

TEST_F(MixtureUpdatePass, TrainsAsReprojectAndMixtureTrainOneFrameLater) {
  GpuScene scene(device, providedScene("cornell-box"));
  const char* schedules[] = {
      R"({ "rule": "stepwise", "window": 7, "fixedSamples": 25, "allSamples": true })",
      R"({ "rule": "stepwise", "window": 7, "fixedSamples": 25, "interval": 4, "freshEpochs": 3 })",
      R"({ "window": 5 })"};  // the paper's rule and window
  for (const char* params : schedules) {
    SCOPED_TRACE(params);
    auto separate = build(scene, separateGraph(params), "separate.json");
    auto fused = build(scene, fusedGraph(params), "fused.json");
    std::vector<float> trainedLastFrame;
    bool trained = false;
    for (int f = 0; f < 7; ++f) {
      separate->execute();
      fused->execute();
      ASSERT_EQ(readTexture(device, fused->texture("trace.color")),
                readTexture(device, separate->texture("trace.color")))
          << "frame " << f;
      std::vector<float> fusedState = readTexture(device, fused->texture("update.mixtureMoments"));
      std::vector<float> s = readTexture(device, fused->texture("update.mixtureState"));
      fusedState.insert(fusedState.end(), s.begin(), s.end());
      if (f > 0) {
        ASSERT_EQ(fusedState, trainedLastFrame) << "frame " << f;
      }
      trainedLastFrame = readTexture(device, separate->texture("train.mixtureMoments"));
      s = readTexture(device, separate->texture("train.mixtureState"));
      trainedLastFrame.insert(trainedLastFrame.end(), s.begin(), s.end());
      for (size_t i = 2; i < s.size(); i += 4) trained = trained || s[i] >= 1.0f;
    }
    EXPECT_TRUE(trained) << "no pixel ever trained";
  }
}

}  // namespace
}  // namespace guidegraph::test
