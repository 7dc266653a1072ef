// Issue 31: a mirrored (negative-scale) node with a normal map renders as the mirror image of
// its unmirrored twin. A mirror flips the tangent frame's handedness: the loader must carry
// the tangent through the node's matrix and flip the bitangent sign, or the mapped normal
// tilts the wrong way on one axis. The map tilts the normal along both tangent axes, so an
// error in either the tangent or the bitangent shows.

#include "guidegraph/gpu_scene.h"
#include "guidegraph/resource.h"
#include "scene/test_util.h"
#include "test_common.h"

namespace guidegraph::test {
namespace {

using nlohmann::json;

// A 2 x 2 quad at z = 0 with tangents along +x, facing a camera at z = 2; its normal map is
// one texel value, tangent-space (0.4, 0.4, 0.825). `mirrored`: the node scales x by -1.
std::string normalMappedQuad(bool mirrored) {
  GltfBuilder b;
  json& doc = b.doc();
  int pos = b.addFloats({-1, -1, 0, 1, -1, 0, 1, 1, 0, -1, 1, 0}, "VEC3");
  int nrm = b.addFloats({0, 0, 1, 0, 0, 1, 0, 0, 1, 0, 0, 1}, "VEC3");
  int tan = b.addFloats({1, 0, 0, 1, 1, 0, 0, 1, 1, 0, 0, 1, 1, 0, 0, 1}, "VEC4");
  int uv = b.addFloats({0, 1, 1, 1, 1, 0, 0, 0}, "VEC2");
  int idx = b.addIndicesU16({0, 1, 2, 0, 2, 3});
  doc["meshes"] = {{{"primitives",
                     {{{"attributes",
                        {{"POSITION", pos}, {"NORMAL", nrm}, {"TANGENT", tan}, {"TEXCOORD_0", uv}}},
                       {"indices", idx},
                       {"material", 0}}}}}};
  json node = {{"mesh", 0}};
  if (mirrored) node["scale"] = {-1, 1, 1};
  b.addNode(node);
  doc["cameras"] = {
      {{"type", "perspective"}, {"perspective", {{"yfov", 0.785398}, {"znear", 0.01}}}}};
  b.addNode({{"camera", 0}, {"translation", {0, 0, 2}}});
  // 0.5 + 0.5 * (0.4, 0.4, 0.825) in 8 bits.
  std::vector<uint8_t> texels;
  for (int i = 0; i < 4 * 4; ++i) texels.insert(texels.end(), {179, 179, 233, 255});
  doc["images"] = {{{"uri", "data:image/png;base64," + base64(encodePng(4, 4, texels))}}};
  doc["textures"] = {{{"source", 0}}};
  doc["materials"] = {
      {{"normalTexture", {{"index", 0}}}, {"pbrMetallicRoughness", {{"metallicFactor", 0.0}}}}};
  return b.str();
}

class MirroredNormalMap : public GraphTest {
 protected:
  // The shading normals GBuffer writes (normW), rows top first.
  std::vector<glm::vec3> shadingNormals(bool mirrored, const std::string& method) {
    TempDir dir;
    writeFile(dir / "quad.gltf", normalMappedQuad(mirrored));
    auto scene = std::make_shared<const Scene>(loadScene(dir / "quad.gltf"));
    GpuScene gpu(device, scene);
    GraphOptions options;
    options.width = options.height = kSize;
    options.scene = &gpu;
    Graph graph(device, registry, *shaders,
                GraphDesc::parse(R"({ "passes": { "gbuffer": { "type": "GBuffer",
                                      "params": { "method": ")" +
                                     method + R"(" } } }, "outputs": ["gbuffer.normW"] })",
                                 "gbuffer.json"),
                options);
    graph.execute();
    std::vector<float> image = readTexture(device, graph.texture("gbuffer.normW"));
    std::vector<glm::vec3> normals(size_t(kSize) * kSize);
    for (size_t i = 0; i < normals.size(); ++i)
      normals[i] = glm::vec3(image[4 * i], image[4 * i + 1], image[4 * i + 2]);
    return normals;
  }
  static constexpr uint32_t kSize = 32;
};

TEST_F(MirroredNormalMap, RendersAsTheMirrorImageOfItsUnmirroredTwin) {
  for (const char* method : {"raster", "raycast"}) {
    SCOPED_TRACE(method);
    std::vector<glm::vec3> twin = shadingNormals(false, method);
    std::vector<glm::vec3> mirrored = shadingNormals(true, method);
    // The map does tilt the twin's normal along +x and +y (so the comparison sees the map).
    glm::vec3 centre = twin[size_t(kSize / 2) * kSize + kSize / 2];
    EXPECT_NEAR(centre.x, 0.4f, 0.02f);
    EXPECT_NEAR(centre.y, 0.4f, 0.02f);
    EXPECT_NEAR(centre.z, 0.825f, 0.02f);
    int covered = 0;
    for (uint32_t y = 0; y < kSize; ++y) {
      for (uint32_t x = 0; x < kSize; ++x) {
        glm::vec3 n = twin[size_t(y) * kSize + x];
        glm::vec3 m = mirrored[size_t(y) * kSize + (kSize - 1 - x)];
        if (glm::length(n) == 0.0f) {
          EXPECT_EQ(glm::length(m), 0.0f) << "pixel " << x << "," << y << ": coverage";
          continue;
        }
        ++covered;
        // The mirror image: x negated, y and z kept.
        EXPECT_NEAR(m.x, -n.x, 1e-3f) << "pixel " << x << "," << y;
        EXPECT_NEAR(m.y, n.y, 1e-3f) << "pixel " << x << "," << y << ": bitangent sign";
        EXPECT_NEAR(m.z, n.z, 1e-3f) << "pixel " << x << "," << y;
        if (testing::Test::HasFailure()) return;
      }
    }
    EXPECT_GT(covered, int(kSize * kSize / 4));
  }
}

}  // namespace
}  // namespace guidegraph::test
