// Broken inputs must fail with an Error that says which file, which field and what was expected.

#include <cmath>
#include <limits>

#include "test_util.h"

namespace guidegraph::test {
namespace {

using nlohmann::json;
using ::testing::HasSubstr;

// Runs `load` and returns the Error's message (fails the test if nothing is thrown).
template <typename F>
std::string errorOf(F&& load) {
  try {
    load();
  } catch (const Error& e) {
    return e.what();
  }
  ADD_FAILURE() << "expected guidegraph::Error";
  return {};
}

// A valid one-triangle glTF, edited by each test.
GltfBuilder oneTriangle(const std::vector<float>& positions = {0, 0, 0, 1, 0, 0, 0, 1, 0}) {
  GltfBuilder b;
  int pos = b.addFloats(positions, "VEC3");
  b.doc()["meshes"] = {{{"primitives", {{{"attributes", {{"POSITION", pos}}}}}}}};
  b.addNode({{"mesh", 0}});
  return b;
}

TEST(Errors, MissingFile) {
  TempDir dir;
  std::string msg = errorOf([&] { loadScene(dir / "nope.gltf"); });
  EXPECT_THAT(msg, HasSubstr("nope.gltf"));
  EXPECT_THAT(msg, HasSubstr("file not found"));
  msg = errorOf([&] { loadScene(dir / "nope.scene.json"); });
  EXPECT_THAT(msg, HasSubstr("nope.scene.json: file not found"));
  msg = errorOf([&] { loadScene(dir / "scene.obj"); });
  EXPECT_THAT(msg, HasSubstr("expected .gltf, .glb or .scene.json"));
}

TEST(Errors, BrokenGltfReportsTinygltfError) {
  TempDir dir;
  writeFile(dir / "broken.gltf", "{ \"asset\": { \"version\": \"2.0\" }, \"nodes\": [ ");
  std::string msg = errorOf([&] { loadScene(dir / "broken.gltf"); });
  EXPECT_THAT(msg, HasSubstr("broken.gltf: broken glTF: "));
  writeFile(dir / "broken.glb", "glTF but not really");
  msg = errorOf([&] { loadScene(dir / "broken.glb"); });
  EXPECT_THAT(msg, HasSubstr("broken.glb: broken glTF: "));
}

TEST(Errors, MalformedSceneJson) {
  TempDir dir;
  writeFile(dir / "bad.scene.json", "{ \"gltf\": \"x.gltf\", ");
  std::string msg = errorOf([&] { loadScene(dir / "bad.scene.json"); });
  // FILE:LINE:COLUMN, as for graph files: the error is at the end of input, line 1.
  EXPECT_THAT(msg, HasSubstr("bad.scene.json:1:"));
  EXPECT_THAT(msg, HasSubstr("JSON syntax error"));
}

TEST(Errors, MissingTextureUri) {
  TempDir dir;
  GltfBuilder b = oneTriangle();
  b.doc()["meshes"][0]["primitives"][0]["material"] = 0;
  b.doc()["materials"] = {{{"pbrMetallicRoughness", {{"baseColorTexture", {{"index", 0}}}}}}};
  b.doc()["textures"] = {{{"source", 0}}};
  b.doc()["images"] = {{{"uri", "textures/missing.png"}}};
  writeFile(dir / "tex.gltf", b.str());
  std::string msg = errorOf([&] { loadScene(dir / "tex.gltf"); });
  EXPECT_THAT(msg, HasSubstr("tex.gltf: images[0].uri: texture file not found: "));
  EXPECT_THAT(msg, HasSubstr("missing.png"));

  // Not decoding textures means not needing the file.
  LoadOptions options;
  options.loadTextures = false;
  EXPECT_NO_THROW(loadScene(dir / "tex.gltf", options));
}

TEST(Errors, CorruptEmbeddedImage) {
  TempDir dir;
  GltfBuilder b = oneTriangle();
  b.doc()["textures"] = {{{"source", 0}}};
  b.doc()["images"] = {{{"uri", "data:image/png;base64," + base64({1, 2, 3, 4, 5, 6, 7, 8})}}};
  writeFile(dir / "corrupt.gltf", b.str());
  std::string msg = errorOf([&] { loadScene(dir / "corrupt.gltf"); });
  EXPECT_THAT(msg, HasSubstr("corrupt.gltf: images[0]: cannot decode image"));
}

TEST(Errors, NanPositionNamesAccessor) {
  TempDir dir;
  float nan = std::numeric_limits<float>::quiet_NaN();
  writeFile(dir / "nan.gltf", oneTriangle({0, 0, 0, 1, nan, 0, 0, 1, 0}).str());
  std::string msg = errorOf([&] { loadScene(dir / "nan.gltf"); });
  EXPECT_THAT(msg, HasSubstr("nan.gltf: accessors[0] (meshes[0].primitives[0] POSITION)"));
  EXPECT_THAT(msg, HasSubstr("non-finite value (NaN or Inf) in element 1"));
}

TEST(Errors, InfiniteUvNamesAccessor) {
  TempDir dir;
  GltfBuilder b = oneTriangle();
  float inf = std::numeric_limits<float>::infinity();
  int uv = b.addFloats({0, 0, inf, 0, 0, 1}, "VEC2");
  b.doc()["meshes"][0]["primitives"][0]["attributes"]["TEXCOORD_0"] = uv;
  writeFile(dir / "inf.gltf", b.str());
  EXPECT_THAT(errorOf([&] { loadScene(dir / "inf.gltf"); }),
              HasSubstr("accessors[1] (meshes[0].primitives[0] TEXCOORD_0): non-finite"));
}

TEST(Errors, IndexOutOfRange) {
  TempDir dir;
  GltfBuilder b = oneTriangle();
  b.doc()["meshes"][0]["primitives"][0]["indices"] = b.addIndicesU16({0, 1, 7});
  writeFile(dir / "idx.gltf", b.str());
  EXPECT_THAT(errorOf([&] { loadScene(dir / "idx.gltf"); }),
              HasSubstr("accessors[1]: index 7 at element 2 is out of range (3 vertices)"));
}

TEST(Errors, UnsupportedRequiredExtension) {
  TempDir dir;
  GltfBuilder b = oneTriangle();
  b.doc()["extensionsUsed"] = {"EXT_mesh_gpu_instancing"};
  b.doc()["extensionsRequired"] = {"EXT_mesh_gpu_instancing"};
  writeFile(dir / "instancing.gltf", b.str());
  EXPECT_THAT(errorOf([&] { loadScene(dir / "instancing.gltf"); }),
              HasSubstr("instancing.gltf: extensionsRequired: unsupported extension "
                        "'EXT_mesh_gpu_instancing' (the file cannot be read without it; "
                        "supported: EXT_meshopt_compression, KHR_draco_mesh_compression"));
}

// Scene description type errors: the message is "<file>: <json path>: <expectation>".
class SceneJsonErrors : public ::testing::Test {
 protected:
  void SetUp() override { writeFile(dir / "tri.gltf", oneTriangle().str()); }

  std::string errorFor(json desc) {
    writeFile(file, desc.dump());
    return errorOf([&] { loadScene(file); });
  }

  TempDir dir;
  std::filesystem::path file = dir / "x.scene.json";
  std::string label = file.string();
};

TEST_F(SceneJsonErrors, SunDirectionType) {
  std::string msg =
      errorFor({{"gltf", "tri.gltf"}, {"sun", {{"direction", "up"}, {"radiance", {1, 1, 1}}}}});
  EXPECT_EQ(msg, label + ": sun.direction: expected an array of 3 numbers");
  msg = errorFor({{"gltf", "tri.gltf"}, {"sun", {{"direction", {0, 1}}, {"radiance", {1, 1, 1}}}}});
  EXPECT_EQ(msg, label + ": sun.direction: expected an array of 3 numbers");
  msg = errorFor(
      {{"gltf", "tri.gltf"}, {"sun", {{"direction", {0, 0, 0}}, {"radiance", {1, 1, 1}}}}});
  EXPECT_EQ(msg, label + ": sun.direction: expected a non-zero vector");
  msg = errorFor({{"gltf", "tri.gltf"}, {"sun", {{"direction", {0, 1, 0}}}}});
  EXPECT_EQ(msg, label + ": sun.radiance: missing required field");
}

TEST_F(SceneJsonErrors, GltfField) {
  EXPECT_EQ(
      errorFor({{"sun", nullptr}}),
      label + ": gltf: expected a string (path of a .gltf or .glb file, relative to this file)");
  EXPECT_THAT(errorFor({{"gltf", "absent.gltf"}}), HasSubstr(label + ": gltf: file not found: "));
  EXPECT_EQ(errorFor(json::array({1, 2})), label + ": expected a JSON object at the top level");
}

TEST_F(SceneJsonErrors, MaterialOverrides) {
  EXPECT_EQ(errorFor({{"gltf", "tri.gltf"}, {"materialOverrides", {{"name", "default"}}}}),
            label + ": materialOverrides: expected an array of objects");
  EXPECT_EQ(errorFor({{"gltf", "tri.gltf"},
                      {"materialOverrides", {{{"name", "default"}, {"roughness", "high"}}}}}),
            label + ": materialOverrides[0].roughness: expected a number");
  EXPECT_EQ(errorFor({{"gltf", "tri.gltf"},
                      {"materialOverrides", {{{"name", "default"}, {"metallic", 2}}}}}),
            label + ": materialOverrides[0].metallic: expected a number in [0, 1]");
  EXPECT_EQ(errorFor({{"gltf", "tri.gltf"},
                      {"materialOverrides", {{{"name", "default"}, {"baseColor", {1, 1}}}}}}),
            label + ": materialOverrides[0].baseColor: expected an array of 3 or 4 numbers");
  EXPECT_EQ(errorFor({{"gltf", "tri.gltf"}, {"materialOverrides", {{{"name", "gold"}}}}}),
            label + ": materialOverrides[0].name: no material named 'gold' (materials: 'default')");
  EXPECT_EQ(errorFor({{"gltf", "tri.gltf"}, {"materialOverrides", {{{"index", 3}}}}}),
            label + ": materialOverrides[0].index: material 3 does not exist (1 materials)");
  EXPECT_EQ(errorFor({{"gltf", "tri.gltf"}, {"materialOverrides", {{{"roughness", 0.5}}}}}),
            label + ": materialOverrides[0]: expected exactly one of \"name\" or \"index\"");
}

TEST_F(SceneJsonErrors, UnknownFieldsAreRejected) {
  EXPECT_EQ(errorFor({{"gltf", "tri.gltf"}, {"sunn", {}}}),
            label +
                ": sunn: unknown field (expected one of: description, gltf, materialOverrides, "
                "sun, environment, camera, cameraPath)");
  EXPECT_THAT(errorFor({{"gltf", "tri.gltf"},
                        {"camera", {{"position", {0, 0, 0}}, {"target", {0, 0, 1}}, {"fov", 40}}}}),
              HasSubstr(label + ": camera.fov: unknown field"));
}

TEST_F(SceneJsonErrors, CameraEnvironmentAndPath) {
  EXPECT_EQ(errorFor({{"gltf", "tri.gltf"}, {"camera", {{"position", {0, 0, 0}}}}}),
            label + ": camera.target: missing required field");
  EXPECT_EQ(
      errorFor(
          {{"gltf", "tri.gltf"},
           {"camera",
            {{"position", {0, 0, 0}}, {"target", {0, 0, 1}}, {"verticalFovDegrees", "wide"}}}}),
      label + ": camera.verticalFovDegrees: expected a number");
  EXPECT_THAT(errorFor({{"gltf", "tri.gltf"}, {"environment", {{"path", "sky.hdr"}}}}),
              HasSubstr(label + ": environment.path: file not found: "));
  EXPECT_EQ(errorFor({{"gltf", "tri.gltf"}, {"environment", {{"path", 5}}}}),
            label + ": environment.path: expected a string");
  EXPECT_EQ(errorFor({{"gltf", "tri.gltf"},
                      {"cameraPath",
                       {{{"time", 1}, {"position", {0, 0, 0}}, {"target", {0, 0, 1}}},
                        {{"time", 0}, {"position", {0, 0, 0}}, {"target", {0, 0, 1}}}}}}),
            label + ": cameraPath[1].time: expected keyframe times in non-decreasing order");
  EXPECT_EQ(
      errorFor({{"gltf", "tri.gltf"},
                {"cameraPath", {{{"time", 0}, {"position", {0, 0, "z"}}, {"target", {0, 0, 1}}}}}}),
      label + ": cameraPath[0].position: expected an array of 3 numbers");
}

}  // namespace
}  // namespace guidegraph::test
