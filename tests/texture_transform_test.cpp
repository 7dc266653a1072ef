// KHR_texture_transform acts where the shaders look textures up: a quad whose texture is red
// on the left half and green on the right is rendered by the GBuffer pass with no transform,
// an offset of half a texture and a rotation by pi; the base colour output shows the halves
// swapped by both transforms.

#include <numbers>

#include "guidegraph/gpu_scene.h"
#include "guidegraph/resource.h"
#include "scene/test_util.h"
#include "test_common.h"

namespace guidegraph::test {
namespace {

using nlohmann::json;

// A 2 x 2 quad at z = 0 facing a camera at z = 2, uv (0, 0) at its top left, with an 8 x 8
// texture red in columns 0-3 and green in 4-7.
std::string quadFile(const json& transform) {
  GltfBuilder b;
  json& doc = b.doc();
  doc["extensionsUsed"] = {"KHR_texture_transform"};
  int pos = b.addFloats({-1, -1, 0, 1, -1, 0, 1, 1, 0, -1, 1, 0}, "VEC3");
  int nrm = b.addFloats({0, 0, 1, 0, 0, 1, 0, 0, 1, 0, 0, 1}, "VEC3");
  int uv = b.addFloats({0, 1, 1, 1, 1, 0, 0, 0}, "VEC2");
  int idx = b.addIndicesU16({0, 1, 2, 0, 2, 3});
  doc["meshes"] = {{{"primitives",
                     {{{"attributes", {{"POSITION", pos}, {"NORMAL", nrm}, {"TEXCOORD_0", uv}}},
                       {"indices", idx},
                       {"material", 0}}}}}};
  b.addNode({{"mesh", 0}});
  doc["cameras"] = {
      {{"type", "perspective"}, {"perspective", {{"yfov", 0.785398}, {"znear", 0.01}}}}};
  b.addNode({{"camera", 0}, {"translation", {0, 0, 2}}});
  std::vector<uint8_t> texels;
  for (int y = 0; y < 8; ++y)
    for (int x = 0; x < 8; ++x)
      texels.insert(texels.end(), x < 4 ? std::initializer_list<uint8_t>{255, 0, 0, 255}
                                        : std::initializer_list<uint8_t>{0, 255, 0, 255});
  doc["images"] = {{{"uri", "data:image/png;base64," + base64(encodePng(8, 8, texels))}}};
  doc["textures"] = {{{"source", 0}}};
  json baseColorTexture = {{"index", 0}};
  if (!transform.is_null()) baseColorTexture["extensions"] = {{"KHR_texture_transform", transform}};
  doc["materials"] = {{{"pbrMetallicRoughness",
                        {{"baseColorTexture", baseColorTexture}, {"metallicFactor", 0.0}}}}};
  return b.str();
}

class TextureTransformRender : public GraphTest {
 protected:
  // Base colour at a quarter and three quarters of the width, on the middle row.
  std::pair<glm::vec3, glm::vec3> leftAndRight(const json& transform) {
    TempDir dir;
    writeFile(dir / "quad.gltf", quadFile(transform));
    auto scene = std::make_shared<const Scene>(loadScene(dir / "quad.gltf"));
    GpuScene gpu(device, scene);
    constexpr uint32_t size = 32;
    GraphOptions options;
    options.width = options.height = size;
    options.scene = &gpu;
    Graph graph(device, registry, *shaders,
                GraphDesc::parse(R"({ "passes": { "gbuffer": { "type": "GBuffer" } },
                                      "outputs": ["gbuffer.baseColor"] })",
                                 "gbuffer.json"),
                options);
    graph.execute();
    std::vector<float> image = readTexture(device, graph.texture("gbuffer.baseColor"));
    auto at = [&](uint32_t x) {
      size_t i = 4 * (size_t(size / 2) * size + x);
      return glm::vec3(image[i], image[i + 1], image[i + 2]);
    };
    return {at(size / 8), at(size - size / 8)};
  }
};

bool isRed(glm::vec3 c) {
  return c.r > 0.9f && c.g < 0.1f;
}
bool isGreen(glm::vec3 c) {
  return c.g > 0.9f && c.r < 0.1f;
}

TEST_F(TextureTransformRender, OffsetAndRotationMoveTheLookup) {
  auto [left, right] = leftAndRight(json());
  EXPECT_TRUE(isRed(left)) << left.r << " " << left.g;
  EXPECT_TRUE(isGreen(right)) << right.r << " " << right.g;

  // Half a texture to the right (the sampler repeats): the halves swap.
  std::tie(left, right) = leftAndRight({{"offset", {0.5, 0.0}}});
  EXPECT_TRUE(isGreen(left)) << left.r << " " << left.g;
  EXPECT_TRUE(isRed(right)) << right.r << " " << right.g;

  // A half turn maps u to -u: the halves swap as well.
  std::tie(left, right) = leftAndRight({{"rotation", std::numbers::pi}});
  EXPECT_TRUE(isGreen(left)) << left.r << " " << left.g;
  EXPECT_TRUE(isRed(right)) << right.r << " " << right.g;

  // Scale, then offset: u = 0.2 -> 0.9 (green), u = 0.82 -> 2.14 -> 0.14 (red).
  std::tie(left, right) = leftAndRight({{"scale", {2.0, 1.0}}, {"offset", {0.5, 0.0}}});
  EXPECT_TRUE(isGreen(left)) << left.r << " " << left.g;
  EXPECT_TRUE(isRed(right)) << right.r << " " << right.g;
}

}  // namespace
}  // namespace guidegraph::test
