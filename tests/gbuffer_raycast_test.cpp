// GBuffer's two methods, rasterizing and ray casting, write the same G-buffer: coverage,
// position, normals, material, emission, motion and depth agree pixel for pixel, except at
// silhouettes, where a pixel centre meets a triangle edge.
#include <cmath>
#include <glm/glm.hpp>

#include "guidegraph/gpu_scene.h"
#include "test_common.h"

namespace guidegraph::test {
namespace {

class GBufferMethods : public GraphTest, public ::testing::WithParamInterface<const char*> {
 protected:
  struct Channels {
    std::vector<float> posW, normW, faceNormalW, baseColor, specRough, emissive, mvec, linearZ;
  };

  // Two frames, the camera moved between them, so the motion vectors are not zero; jittered,
  // so the sub-pixel offsets must agree too.
  Channels render(GpuScene& scene, const std::string& method, uint32_t w, uint32_t h) {
    std::string json =
        R"({"passes": {"gbuffer": {"type": "GBuffer", "params": {"jitter": true, "method": ")" +
        method + R"("}}}, "outputs": ["gbuffer.posW", "gbuffer.normW",
        "gbuffer.faceNormalW", "gbuffer.baseColor", "gbuffer.specRough", "gbuffer.emissive",
        "gbuffer.mvec", "gbuffer.linearZ"]})";
    GraphOptions options;
    options.width = w;
    options.height = h;
    options.scene = &scene;
    Graph graph(device, registry, *shaders, GraphDesc::parse(json, "gbuffer.json"), options);
    Camera camera = scene.camera();
    graph.setCamera(camera);
    graph.execute();
    camera.position += glm::vec3(0.02f, -0.01f, 0.03f) * glm::length(scene.bounds().diagonal());
    graph.setCamera(camera);
    graph.execute();
    Channels c;
    auto read = [&](const char* port) { return readTexture(device, graph.texture(port)); };
    c.posW = read("gbuffer.posW");
    c.normW = read("gbuffer.normW");
    c.faceNormalW = read("gbuffer.faceNormalW");
    c.baseColor = read("gbuffer.baseColor");
    c.specRough = read("gbuffer.specRough");
    c.emissive = read("gbuffer.emissive");
    c.mvec = read("gbuffer.mvec");
    c.linearZ = read("gbuffer.linearZ");
    return c;
  }
};

TEST_P(GBufferMethods, RayCastingWritesTheRasterGBuffer) {
  auto scene =
      std::string(GetParam()) == "masked-screen" ? maskedScreenScene() : providedScene(GetParam());
  GpuScene gpu(device, scene);
  const uint32_t w = 64, h = 36;
  Channels raster = render(gpu, "raster", w, h), raycast = render(gpu, "raycast", w, h);
  float scale = glm::length(scene->bounds.diagonal());
  size_t pixels = size_t(w) * h, covered = 0, coverageAgrees = 0, agree = 0;
  std::vector<double> slopeRatios;
  for (size_t i = 0; i < pixels; ++i) {
    bool a = raster.posW[4 * i + 3] != 0.0f, b = raycast.posW[4 * i + 3] != 0.0f;
    coverageAgrees += a == b;
    if (!a || !b) continue;
    ++covered;
    auto vec = [&](const std::vector<float>& v, size_t n) {
      return glm::vec4(v[n * i], v[n * i + 1], n > 2 ? v[n * i + 2] : 0.0f,
                       n > 3 ? v[n * i + 3] : 0.0f);
    };
    glm::vec4 pa = vec(raster.posW, 4), pb = vec(raycast.posW, 4);
    glm::vec4 na = vec(raster.normW, 4), nb = vec(raycast.normW, 4);
    bool same =
        glm::length(glm::vec3(pa - pb)) < 1e-3f * scale &&
        glm::dot(glm::vec3(na), glm::vec3(nb)) > 0.999f && na.w == nb.w &&
        glm::dot(glm::vec3(vec(raster.faceNormalW, 4)), glm::vec3(vec(raycast.faceNormalW, 4))) >
            0.999f &&
        glm::length(vec(raster.baseColor, 4) - vec(raycast.baseColor, 4)) < 2e-3f &&
        glm::length(vec(raster.specRough, 4) - vec(raycast.specRough, 4)) < 2e-3f &&
        glm::length(vec(raster.emissive, 4) - vec(raycast.emissive, 4)) <
            2e-3f * (1.0f + glm::length(vec(raster.emissive, 4))) &&
        glm::length(vec(raster.mvec, 2) - vec(raycast.mvec, 2)) < 2e-4f &&
        std::abs(raster.linearZ[2 * i] - raycast.linearZ[2 * i]) < 1e-3f * raster.linearZ[2 * i];
    agree += same;
    // Mesa 22.3's rasterizer reports fwidth(depth) = 2 depth where a quad's helper lanes are
    // empty (the shader ball's small triangles): a driver fault, left out of the comparison.
    float rasterSlope = raster.linearZ[2 * i + 1];
    if (same && rasterSlope > 0.0f && rasterSlope < 1.5f * raster.linearZ[2 * i]) {
      slopeRatios.push_back(raycast.linearZ[2 * i + 1] / raster.linearZ[2 * i + 1]);
    }
  }
  ASSERT_GT(covered, pixels / 8) << GetParam();
  EXPECT_GE(double(coverageAgrees), 0.98 * double(pixels)) << GetParam();
  EXPECT_GE(double(agree), 0.95 * double(covered))
      << GetParam() << ": " << agree << " of " << covered;
  // The depth slope is a derivative either way (the rasterizer's over a 2x2 quad, ours over
  // the hit's tangent plane): the same size, not the same value.
  if (slopeRatios.size() < covered / 4) {
    std::printf(
        "%s: %zu of %zu raster depth slopes are usable (the rest are 2 depth), so the "
        "slopes are not compared on this driver\n",
        GetParam(), slopeRatios.size(), covered);
    return;
  }
  std::nth_element(slopeRatios.begin(), slopeRatios.begin() + slopeRatios.size() / 2,
                   slopeRatios.end());
  EXPECT_NEAR(slopeRatios[slopeRatios.size() / 2], 1.0, 0.25) << GetParam();
}

INSTANTIATE_TEST_SUITE_P(Scenes, GBufferMethods,
                         ::testing::Values("cornell-box", "shaderball", "glossy-floor",
                                           "masked-screen"));

}  // namespace
}  // namespace guidegraph::test
