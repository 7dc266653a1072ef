// Loads the shared real scenes and checks what the renderer relies on.

#include <cmath>

#include "test_util.h"

namespace guidegraph::test {
namespace {

TEST(CornellBox, GeometryMaterialsAndEmitter) {
  GG_REQUIRE_SCENE(path, "cornell-box/cornell-box.gltf");
  Scene scene = loadScene(path);
  EXPECT_EQ(scene.triangleCount(), 32u);
  EXPECT_EQ(scene.indices.size(), 3 * scene.triangleCount());
  EXPECT_EQ(scene.materials.size(), 4u);

  const Material& light = scene.materials[0];
  EXPECT_EQ(light.name, "light");
  EXPECT_FLOAT_EQ(light.emissiveStrength, 17.0f);  // KHR_materials_emissive_strength
  EXPECT_NEAR(light.emission().g, 0.7058823529f * 17.0f, 1e-4f);

  // The light is one quad: two triangles, with emission times strength as radiance.
  ASSERT_EQ(scene.emissiveTriangles.size(), 2u);
  float area = 0.0f;
  for (const EmissiveTriangle& e : scene.emissiveTriangles) {
    EXPECT_EQ(scene.triangleMaterials[e.triangle], 0u);
    EXPECT_NEAR(e.radiance.r, 17.0f, 1e-4f);
    EXPECT_NEAR(e.power, 3.14159265f * e.area * luminance(e.radiance), 1e-3f);
    area += e.area;
  }
  EXPECT_NEAR(area, 1.30f * 1.05f, 1e-3f);  // the 1.30 m x 1.05 m light quad

  // The camera comes from the glTF camera node (yfov 0.686 rad, at z = -8 looking +z).
  ASSERT_EQ(scene.gltfCameras.size(), 1u);
  EXPECT_NEAR(scene.camera.verticalFovDegrees, 39.3076f, 1e-3f);
  EXPECT_NEAR(scene.camera.position.z, -8.0f, 1e-4f);
  EXPECT_NEAR(scene.camera.forward().z, 1.0f, 1e-4f);

  SceneFeatures f = detectFeatures(scene);
  SceneFeatures expected;
  expected.emissiveTriangles = true;
  EXPECT_EQ(f, expected);
  ASSERT_EQ(f.defines().size(), 1u);
  EXPECT_EQ(f.defines()[0],
            std::make_pair(std::string("HAS_EMISSIVE_TRIANGLES"), std::string("1")));
}

TEST(Sponza, GeometryOnlyGetsFlatNormalsAndDefaultMaterial) {
  GG_REQUIRE_SCENE(path, "sponza/sponza.glb");
  Scene scene = loadScene(path);
  EXPECT_EQ(scene.triangleCount(), 187364u);
  // No NORMAL attribute: vertices are unwelded so each triangle carries its face normal.
  EXPECT_EQ(scene.vertices.size(), 3 * scene.triangleCount());
  for (size_t t = 0; t < scene.triangleCount(); t += 997) {
    glm::uvec3 tri = scene.triangle(t);
    const Vertex& v = scene.vertices[tri.x];
    EXPECT_NEAR(glm::length(v.normal), 1.0f, 1e-4f);
  }
  ASSERT_EQ(scene.materials.size(), 1u);
  EXPECT_EQ(scene.materials[0].name, "default");
  // Nothing emits light, so the loader adds its neutral white environment, and says so.
  SceneFeatures lit;
  lit.envMap = true;
  EXPECT_EQ(detectFeatures(scene), lit);
  EXPECT_EQ(lit.defines(),
            (std::vector<std::pair<std::string, std::string>>{{"HAS_ENV_MAP", "1"}}));
  EXPECT_THAT(scene.warnings, ::testing::Contains(::testing::HasSubstr("no light")));
  EXPECT_FALSE(scene.bounds.empty());
}

TEST(ShaderBall, EmbeddedTexturesAndEmission) {
  GG_REQUIRE_SCENE(path, "shaderball/shaderball.glb");
  Scene scene = loadScene(path);
  EXPECT_EQ(scene.triangleCount(), 63856u);
  ASSERT_EQ(scene.textures.size(), 2u);
  for (const SceneTexture& t : scene.textures) {
    EXPECT_GT(t.width, 0u);
    EXPECT_GT(t.height, 0u);
    EXPECT_EQ(t.rgba8.size(), size_t(t.width) * t.height * 4);
    EXPECT_TRUE(t.srgb);  // both are base colour textures
    EXPECT_EQ(t.sampler.magFilter, FilterMode::Linear);
    EXPECT_TRUE(t.sampler.mipmaps);
  }
  EXPECT_EQ(scene.textures[0].name, "neutral.ACEScg");

  SceneFeatures f = detectFeatures(scene);
  EXPECT_TRUE(f.textures);
  EXPECT_TRUE(f.emissiveTriangles);  // material "neutral" has emissiveFactor [1, 1, 1]
  EXPECT_FALSE(f.analyticLights);
  EXPECT_FALSE(f.normalMaps);
  EXPECT_FALSE(f.alphaMask);
  EXPECT_FALSE(f.glossy);
  EXPECT_FALSE(f.sun);
  EXPECT_FALSE(f.envMap);

  TextureAtlas atlas = packTextureAtlas(scene.textures, 1024);
  EXPECT_EQ(atlas.layerCount, 2u);
  EXPECT_LE(atlas.layerSize, 1024u);
  EXPECT_EQ(atlas.layerSize & (atlas.layerSize - 1), 0u);
  EXPECT_EQ(atlas.texels.size(), size_t(atlas.layerSize) * atlas.layerSize * 4 * 2);
  EXPECT_EQ(atlas.layerOfTexture, (std::vector<uint32_t>{0, 1}));
  EXPECT_EQ(atlas.srgbLayers, (std::vector<uint8_t>{1, 1}));
}

TEST(ShaderBall, SkippingTextureDecodeKeepsMetadata) {
  GG_REQUIRE_SCENE(path, "shaderball/shaderball.glb");
  LoadOptions options;
  options.loadTextures = false;
  Scene scene = loadScene(path, options);
  ASSERT_EQ(scene.textures.size(), 2u);
  EXPECT_TRUE(scene.textures[0].rgba8.empty());
  EXPECT_TRUE(detectFeatures(scene).textures);
}

TEST(EnvironmentMap, LoadsHdrAsFloatRgb) {
  GG_REQUIRE_SCENE(path, "hdri/kloppenheim_05_1k.hdr");
  EnvironmentMap env = loadEnvironmentMap(path);
  EXPECT_EQ(env.width, 1024u);
  EXPECT_EQ(env.height, 512u);
  ASSERT_EQ(env.rgb.size(), size_t(env.width) * env.height * 3);
  double sum = 0.0;
  for (float v : env.rgb) sum += v;
  EXPECT_GT(sum / env.rgb.size(), 0.01);
}

TEST(SceneDescription, WrapsSponzaWithOverridesSunEnvironmentAndCameraPath) {
  GG_REQUIRE_SCENE(sponza, "sponza/sponza.glb");
  GG_REQUIRE_SCENE(hdr, "hdri/kloppenheim_05_1k.hdr");
  TempDir dir;
  // Paths are relative to the JSON file.
  auto rel = [&](const std::filesystem::path& p) {
    return std::filesystem::relative(p, dir.path()).generic_string();
  };
  nlohmann::json desc = {
      {"description", "glossy sponza"},
      {"gltf", rel(sponza)},
      {"materialOverrides",
       {{{"name", "*"}, {"baseColor", {0.5, 0.5, 0.5}}, {"roughness", 0.2}, {"metallic", 0.0}}}},
      {"sun",
       {{"direction", {0.0, 2.0, 0.0}}, {"radiance", {10, 9, 8}}, {"angularDiameterDegrees", 0.6}}},
      {"environment", {{"path", rel(hdr)}, {"intensity", 0.5}, {"rotationDegrees", 90}}},
      {"camera", {{"position", {0, 2, 0}}, {"target", {1, 2, 0}}, {"verticalFovDegrees", 60}}},
      {"cameraPath",
       {{{"time", 0.0}, {"position", {0, 0, 0}}, {"target", {0, 0, -1}}},
        {{"time", 2.0}, {"position", {2, 0, 0}}, {"target", {2, 0, -1}}},
        {{"time", 4.0}, {"position", {2, 4, 0}}, {"target", {2, 4, -1}}}}}};
  writeFile(dir / "glossy.scene.json", desc.dump(2));

  Scene scene = loadScene(dir / "glossy.scene.json");
  EXPECT_EQ(scene.triangleCount(), 187364u);
  EXPECT_FLOAT_EQ(scene.materials[0].roughnessFactor, 0.2f);
  EXPECT_FLOAT_EQ(scene.materials[0].baseColorFactor.r, 0.5f);
  ASSERT_TRUE(scene.sun);
  EXPECT_NEAR(scene.sun->direction.y, 1.0f, 1e-6f);  // normalised
  EXPECT_FLOAT_EQ(scene.sun->angularDiameterDegrees, 0.6f);
  ASSERT_TRUE(scene.environment);
  EXPECT_EQ(scene.environment->width, 1024u);
  EXPECT_FLOAT_EQ(scene.environment->intensity, 0.5f);
  EXPECT_FLOAT_EQ(scene.environment->rotationDegrees, 90.0f);
  EXPECT_FLOAT_EQ(scene.camera.verticalFovDegrees, 60.0f);

  SceneFeatures f = detectFeatures(scene);
  EXPECT_TRUE(f.glossy);
  EXPECT_TRUE(f.sun);
  EXPECT_TRUE(f.envMap);
  EXPECT_FALSE(f.emissiveTriangles);

  // Linear interpolation, clamped at both ends; fov etc. come from the camera.
  Camera c = scene.cameraAt(1.0f);
  EXPECT_NEAR(c.position.x, 1.0f, 1e-6f);
  EXPECT_NEAR(c.target.z, -1.0f, 1e-6f);
  EXPECT_FLOAT_EQ(c.verticalFovDegrees, 60.0f);
  EXPECT_NEAR(scene.cameraAt(3.0f).position.y, 2.0f, 1e-6f);
  EXPECT_EQ(scene.cameraAt(-5.0f).position, glm::vec3(0.0f));
  EXPECT_EQ(scene.cameraAt(50.0f).position, glm::vec3(2, 4, 0));
  EXPECT_FLOAT_EQ(scene.cameraPath.duration(), 4.0f);
}

}  // namespace
}  // namespace guidegraph::test
