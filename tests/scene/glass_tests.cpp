// Glass materials (KHR_materials_transmission, KHR_materials_ior, KHR_materials_volume) in
// small glTF files written by the test: the fields, their defaults and named errors for bad
// values.

#include <cmath>
#include <limits>

#include "test_util.h"

namespace guidegraph::test {
namespace {

using nlohmann::json;
using ::testing::HasSubstr;

// One triangle per material, so that every material is used.
void writeGlassFile(const std::filesystem::path& path, const json& materials,
                    const json& required = json::array()) {
  GltfBuilder b;
  json& doc = b.doc();
  doc["extensionsUsed"] = {"KHR_materials_transmission", "KHR_materials_ior",
                           "KHR_materials_volume"};
  if (!required.empty()) doc["extensionsRequired"] = required;
  int pos = b.addFloats({0, 0, 0, 1, 0, 0, 0, 1, 0}, "VEC3");
  int uv = b.addFloats({0, 0, 1, 0, 0, 1}, "VEC2");
  doc["meshes"] = json::array();
  for (size_t i = 0; i < materials.size(); ++i) {
    json primitive = {{"attributes", {{"POSITION", pos}, {"TEXCOORD_0", uv}}},
                      {"material", int(i)}};
    doc["meshes"].push_back({{"primitives", json::array({primitive})}});
    b.addNode({{"mesh", int(i)}});
  }
  doc["materials"] = materials;
  std::vector<uint8_t> grey = {128, 128, 128, 255};
  doc["images"] = {{{"uri", "data:image/png;base64," + base64(encodePng(1, 1, grey))}}};
  doc["textures"] = {{{"source", 0}}};
  writeFile(path, b.str());
}

json glassMaterial(json extensions) {
  return {{"name", "glass"},
          {"pbrMetallicRoughness", {{"metallicFactor", 0.0}, {"roughnessFactor", 0.0}}},
          {"extensions", std::move(extensions)}};
}

TEST(GlassMaterial, ReadsTransmissionIorAndVolume) {
  TempDir dir;
  json materials = {
      glassMaterial({{"KHR_materials_transmission",
                      {{"transmissionFactor", 0.8}, {"transmissionTexture", {{"index", 0}}}}},
                     {"KHR_materials_ior", {{"ior", 1.33}}},
                     {"KHR_materials_volume",
                      {{"thicknessFactor", 0.1},
                       {"attenuationDistance", 2.0},
                       {"attenuationColor", {0.5, 1.0, 0.25}}}}}),
      // Defaults: transmission 0, ior 1.5, clear volume.
      glassMaterial({{"KHR_materials_transmission", json::object()},
                     {"KHR_materials_ior", json::object()},
                     {"KHR_materials_volume", json::object()}}),
      // ior 0: glTF's "Fresnel is 1 everywhere".
      glassMaterial({{"KHR_materials_transmission", {{"transmissionFactor", 1.0}}},
                     {"KHR_materials_ior", {{"ior", 0.0}}}}),
      // No extensions at all.
      {{"name", "plain"}}};
  // Required glass extensions are supported.
  writeGlassFile(dir / "glass.gltf", materials,
                 {"KHR_materials_transmission", "KHR_materials_ior", "KHR_materials_volume"});
  Scene s = loadScene(dir / "glass.gltf");
  ASSERT_EQ(s.materials.size(), 4u);
  const Material& glass = s.materials[0];
  EXPECT_FLOAT_EQ(glass.transmissionFactor, 0.8f);
  EXPECT_EQ(glass.transmissionTexture.texture, 0);
  EXPECT_FLOAT_EQ(glass.ior, 1.33f);
  EXPECT_FLOAT_EQ(glass.thicknessFactor, 0.1f);
  EXPECT_FLOAT_EQ(glass.attenuationDistance, 2.0f);
  EXPECT_FLOAT_EQ(glass.attenuationColor.g, 1.0f);
  EXPECT_TRUE(glass.isTransmissive());
  glm::vec3 sigma = glass.absorption();
  EXPECT_NEAR(sigma.r, std::log(2.0f) / 2.0f, 1e-6f);
  EXPECT_NEAR(sigma.g, 0.0f, 1e-7f);
  EXPECT_NEAR(sigma.b, std::log(4.0f) / 2.0f, 1e-6f);
  // The transmission texture is sampled, so the scene needs the texture atlas.
  EXPECT_TRUE(detectFeatures(s).textures);

  for (const Material& m : {s.materials[1], s.materials[3]}) {
    EXPECT_EQ(m.transmissionFactor, 0.0f) << m.name;
    EXPECT_FALSE(m.transmissionTexture.valid()) << m.name;
    EXPECT_EQ(m.ior, 1.5f) << m.name;
    EXPECT_EQ(m.thicknessFactor, 0.0f) << m.name;
    EXPECT_TRUE(std::isinf(m.attenuationDistance)) << m.name;
    EXPECT_EQ(m.attenuationColor, glm::vec3(1.0f)) << m.name;
    EXPECT_EQ(m.absorption(), glm::vec3(0.0f)) << m.name;
    EXPECT_FALSE(m.isTransmissive()) << m.name;
  }
  EXPECT_EQ(s.materials[2].ior, 0.0f);
  EXPECT_TRUE(s.materials[2].isTransmissive());
}

TEST(GlassMaterial, BlackAttenuationStaysFinite) {
  Material m;
  m.transmissionFactor = 1.0f;
  m.attenuationDistance = 1e-30f;
  m.attenuationColor = glm::vec3(0.0f);
  glm::vec3 sigma = m.absorption();
  EXPECT_TRUE(std::isfinite(sigma.r) && sigma.r > 0.0f);
}

// Each bad value fails with file, field and what was expected.
TEST(GlassMaterial, BadValuesAreNamedErrors) {
  struct Case {
    json extensions;
    std::string message;
  };
  const Case cases[] = {
      {{{"KHR_materials_ior", {{"ior", 0.5}}}},
       "materials[0].extensions.KHR_materials_ior.ior: expected 0 or a number >= 1, got 0.5"},
      {{{"KHR_materials_ior", {{"ior", -1}}}},
       "materials[0].extensions.KHR_materials_ior.ior: expected 0 or a number >= 1, got -1"},
      {{{"KHR_materials_ior", {{"ior", "glass"}}}},
       "KHR_materials_ior.ior: expected 0 or a number >= 1, got \"glass\""},
      {{{"KHR_materials_transmission", {{"transmissionFactor", 1.5}}}},
       "materials[0].extensions.KHR_materials_transmission.transmissionFactor: expected a "
       "number in [0, 1], got 1.5"},
      {{{"KHR_materials_transmission", {{"transmissionFactor", -0.1}}}},
       "transmissionFactor: expected a number in [0, 1], got -0.1"},
      {{{"KHR_materials_transmission", {{"transmissionTexture", {{"index", 7}}}}}},
       "KHR_materials_transmission.transmissionTexture.index: texture 7 does not exist"},
      {{{"KHR_materials_transmission", {{"transmissionTexture", 3}}}},
       "transmissionTexture: expected a textureInfo object with an integer index"},
      {{{"KHR_materials_volume", {{"attenuationDistance", 0}}}},
       "KHR_materials_volume.attenuationDistance: expected a number > 0, got 0"},
      {{{"KHR_materials_volume", {{"attenuationDistance", -2}}}},
       "KHR_materials_volume.attenuationDistance: expected a number > 0, got -2"},
      {{{"KHR_materials_volume", {{"thicknessFactor", -1}}}},
       "KHR_materials_volume.thicknessFactor: expected a number >= 0, got -1"},
      {{{"KHR_materials_volume", {{"attenuationColor", {0.5, 2.0, 0.5}}}}},
       "KHR_materials_volume.attenuationColor: expected 3 numbers in [0, 1]"},
      {{{"KHR_materials_volume", {{"attenuationColor", {0.5, 0.5}}}}},
       "KHR_materials_volume.attenuationColor: expected 3 numbers in [0, 1]"},
  };
  TempDir dir;
  for (const Case& c : cases) {
    std::filesystem::path file = dir / "bad.gltf";
    writeGlassFile(file, json::array({glassMaterial(c.extensions)}));
    std::string message;
    try {
      loadScene(file);
      ADD_FAILURE() << "expected an error for " << c.extensions.dump();
    } catch (const Error& e) {
      message = e.what();
    }
    EXPECT_THAT(message, HasSubstr("bad.gltf")) << c.extensions.dump();
    EXPECT_THAT(message, HasSubstr(c.message)) << c.extensions.dump();
  }
}

}  // namespace
}  // namespace guidegraph::test

namespace guidegraph::test {
namespace {

// A scene description turns a glTF material into glass; its bounds are the extensions'.
TEST(GlassMaterial, SceneDescriptionOverridesMakeGlass) {
  TempDir dir;
  writeGlassFile(dir / "plain.gltf", json::array({{{"name", "window"}}}));
  json desc = {{"gltf", "plain.gltf"},
               {"materialOverrides",
                {{{"name", "window"},
                  {"transmission", 1.0},
                  {"ior", 1.33},
                  {"attenuationColor", {0.5, 1.0, 1.0}},
                  {"attenuationDistance", 0.25}}}}};
  writeFile(dir / "glass.scene.json", desc.dump());
  Scene s = loadScene(dir / "glass.scene.json");
  const Material& m = s.materials[0];
  EXPECT_EQ(m.transmissionFactor, 1.0f);
  EXPECT_FLOAT_EQ(m.ior, 1.33f);
  EXPECT_FLOAT_EQ(m.attenuationDistance, 0.25f);
  EXPECT_NEAR(m.absorption().r, std::log(2.0f) / 0.25f, 1e-5f);

  const std::pair<json, std::string> bad[] = {
      {{{"name", "window"}, {"ior", 0.9}}, "materialOverrides[0].ior: expected 0 or a number"},
      {{{"name", "window"}, {"transmission", 2}}, "materialOverrides[0].transmission"},
      {{{"name", "window"}, {"attenuationColor", {1, 2, 1}}},
       "materialOverrides[0].attenuationColor: expected 3 numbers in [0, 1]"},
      {{{"name", "window"}, {"attenuationDistance", 0}},
       "materialOverrides[0].attenuationDistance"},
  };
  for (const auto& [override, message] : bad) {
    json d = {{"gltf", "plain.gltf"}, {"materialOverrides", json::array({override})}};
    writeFile(dir / "bad.scene.json", d.dump());
    std::string what;
    try {
      loadScene(dir / "bad.scene.json");
    } catch (const Error& e) {
      what = e.what();
    }
    EXPECT_THAT(what, HasSubstr("bad.scene.json")) << override.dump();
    EXPECT_THAT(what, HasSubstr(message)) << override.dump();
  }
}

}  // namespace
}  // namespace guidegraph::test
