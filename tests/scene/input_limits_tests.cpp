// Issue 13: inputs built to crash or mislead the loaders (deep nesting, numbers out of the
// stored type's range, duplicate keys, sizes claimed but not present) fail with an Error that
// names the file, where in it and what was expected.

#include <array>
#include <cstring>
#include <fstream>

#include "guidegraph/image_io.h"
#include "test_util.h"

namespace guidegraph::test {
namespace {

using nlohmann::json;
using ::testing::HasSubstr;
using ::testing::Not;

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

GltfBuilder oneTriangle() {
  GltfBuilder b;
  int pos = b.addFloats({0, 0, 0, 1, 0, 0, 0, 1, 0}, "VEC3");
  b.doc()["meshes"] = {{{"primitives", {{{"attributes", {{"POSITION", pos}}}}}}}};
  b.addNode({{"mesh", 0}});
  return b;
}

std::string nested(size_t depth) {
  return std::string(depth, '[') + std::string(depth, ']');
}

// A scene description next to a valid one-triangle glTF; `body` is the rest of the object.
std::filesystem::path sceneWith(const TempDir& dir, const std::string& body) {
  writeFile(dir / "tri.gltf", oneTriangle().str());
  writeFile(dir / "s.scene.json",
            "{\"gltf\": \"tri.gltf\"" + (body.empty() ? "" : ", " + body) + "}");
  return dir / "s.scene.json";
}

TEST(InputLimits, DeeplyNestedSceneDescriptionIsRefusedNamingFileLineAndLimit) {
  TempDir dir;
  auto file = sceneWith(dir, "\"description\": " + nested(100000));
  std::string msg = errorOf([&] { loadScene(file); });
  EXPECT_THAT(msg, HasSubstr("s.scene.json:1:"));
  EXPECT_THAT(msg, HasSubstr("nesting deeper than 128 levels"));
  // At the limit the nesting itself is fine (the field's type is what is wrong).
  file = sceneWith(dir, "\"description\": " + nested(127));
  msg = errorOf([&] { loadScene(file); });
  EXPECT_THAT(msg, HasSubstr("description: expected a string"));
}

TEST(InputLimits, SceneNumberOutsideDoubleNamesFileAndPosition) {
  TempDir dir;
  auto file = sceneWith(dir, R"("sun": {"direction": [0, 1, 0], "radiance": [1e999, 1, 1]})");
  std::string msg = errorOf([&] { loadScene(file); });
  EXPECT_THAT(msg, HasSubstr("s.scene.json:1:"));
  EXPECT_THAT(msg, HasSubstr("number overflow parsing '1e999'"));
  EXPECT_THAT(msg, Not(HasSubstr("[json.exception")));
}

TEST(InputLimits, SceneNumbersAreCheckedAsTheFloatsTheyBecome) {
  TempDir dir;
  auto file = sceneWith(dir, R"("sun": {"direction": [0, 1, 0], "radiance": [1e39, 1, 1]})");
  EXPECT_THAT(errorOf([&] { loadScene(file); }),
              HasSubstr("s.scene.json: sun.radiance[0]: expected a number within float range "
                        "(magnitude at most 3.4e38), got 1e+39"));
  file = sceneWith(dir, R"("camera": {"position": [1e300, 0, 0], "target": [0, 0, 0]})");
  EXPECT_THAT(errorOf([&] { loadScene(file); }),
              HasSubstr("s.scene.json: camera.position[0]: expected a number within float range"));
  file = sceneWith(dir, R"("environment": {"path": "x.hdr", "rotationDegrees": -1e40})");
  writeFile(dir / "x.hdr", "");
  EXPECT_THAT(errorOf([&] { loadScene(file, LoadOptions{.loadEnvironmentMap = false}); }),
              HasSubstr("environment.rotationDegrees: expected a number within float range"));
  // Floats whose difference overflows: position and target are finite, the view is not.
  file = sceneWith(dir, R"("camera": {"position": [3e38, 0, 0], "target": [-3e38, 0, 0]})");
  EXPECT_THAT(errorOf([&] { loadScene(file); }),
              HasSubstr("camera.target: expected a point whose"));
  // The largest float itself is accepted.
  file = sceneWith(dir, R"("sun": {"direction": [0, 1, 0], "radiance": [3.4e38, 0, 0]})");
  EXPECT_NO_THROW(loadScene(file));
}

TEST(InputLimits, CameraPathKeysFollowTheCameraBlockRules) {
  TempDir dir;
  auto file = sceneWith(dir, R"("camera": {"position": [1, 2, 3], "target": [1, 2, 3]})");
  EXPECT_THAT(errorOf([&] { loadScene(file); }),
              HasSubstr("camera.target: expected a point different from camera.position"));
  file = sceneWith(dir, R"("cameraPath": [{"time": 0, "position": [0, 0, 1], "target": [0, 0, 0]},
                                          {"time": 1, "position": [1, 2, 3], "target": [1, 2, 3]}])");
  EXPECT_THAT(errorOf([&] { loadScene(file); }),
              HasSubstr("s.scene.json: cameraPath[1].target: expected a point different from "
                        "cameraPath[1].position"));
  file = sceneWith(dir,
                   R"("cameraPath": [{"time": 1e39, "position": [0, 0, 1], "target": [0, 0, 0]}])");
  EXPECT_THAT(errorOf([&] { loadScene(file); }),
              HasSubstr("cameraPath[0].time: expected a number within float range"));
}

TEST(InputLimits, DuplicateKeysInSceneDescriptionsAreRejected) {
  TempDir dir;
  auto file = sceneWith(
      dir, R"("sun": {"direction": [0, 1, 0], "radiance": [1, 1, 1], "direction": [1, 0, 0]})");
  EXPECT_THAT(errorOf([&] { loadScene(file); }),
              HasSubstr("s.scene.json: sun.direction: duplicate name"));
  file = sceneWith(
      dir,
      R"("materialOverrides": [{"name": "*"}, {"name": "*", "roughness": 0.5, "roughness": 1}])");
  EXPECT_THAT(errorOf([&] { loadScene(file); }),
              HasSubstr("s.scene.json: materialOverrides[1].roughness: duplicate name"));
}

TEST(InputLimits, DeeplyNestedGltfExtrasAreRefusedBeforeTinygltf) {
  TempDir dir;
  json doc = json::parse(oneTriangle().str());
  std::string text = doc.dump();
  // Insert "extras": [[[[...]]]] 20,000 deep into the first node (tinygltf crashed at 14,500).
  size_t node = text.find("\"nodes\":[{");
  ASSERT_NE(node, std::string::npos);
  text.insert(node + 10, "\"extras\":" + nested(20000) + ",");
  writeFile(dir / "deep.gltf", text);
  std::string msg = errorOf([&] { loadScene(dir / "deep.gltf"); });
  EXPECT_THAT(msg, HasSubstr("deep.gltf:1:"));
  EXPECT_THAT(msg, HasSubstr("nesting deeper than 128 levels"));
}

TEST(InputLimits, DeeplyNestedGlbJsonChunkIsRefused) {
  TempDir dir;
  std::string jsonText = "{\"asset\":{\"version\":\"2.0\"},\"extras\":" + nested(20000) + "}";
  while (jsonText.size() % 4) jsonText += ' ';
  std::string glb = "glTF";
  auto put = [&](uint32_t v) { glb.append(reinterpret_cast<const char*>(&v), 4); };
  put(2);
  put(uint32_t(12 + 8 + jsonText.size()));
  put(uint32_t(jsonText.size()));
  put(0x4E4F534Au);
  glb += jsonText;
  writeFile(dir / "deep.glb", glb);
  EXPECT_THAT(errorOf([&] { loadScene(dir / "deep.glb"); }), HasSubstr("deep.glb:1:"));
}

TEST(InputLimits, NegativeIndicesAccessorIsNamedNotTakenAsAbsent) {
  TempDir dir;
  GltfBuilder b = oneTriangle();
  b.doc()["meshes"][0]["primitives"][0]["indices"] = -4;
  writeFile(dir / "neg.gltf", b.str());
  std::string msg = errorOf([&] { loadScene(dir / "neg.gltf"); });
  EXPECT_THAT(msg, HasSubstr("neg.gltf: meshes[0].primitives[0].indices: expected a non-negative "
                             "integer index, got -4"));
  EXPECT_THAT(msg, Not(HasSubstr("multiple of 3")));
}

TEST(InputLimits, HugeAccessorCountIsRefusedBeforeAllocating) {
  TempDir dir;
  for (bool withView : {true, false}) {
    GltfBuilder b = oneTriangle();
    b.doc()["accessors"][0]["count"] = (uint64_t(1) << 60) + 1;
    if (!withView) b.doc()["accessors"][0].erase("bufferView");
    writeFile(dir / "count.gltf", b.str());
    std::string msg = errorOf([&] { loadScene(dir / "count.gltf"); });
    EXPECT_THAT(msg, HasSubstr("count.gltf: accessors[0]"));
    EXPECT_THAT(msg, HasSubstr("more than the 268435456 an accessor may have"));
    EXPECT_THAT(msg, Not(HasSubstr("max_size")));
  }
  // Just within the count limit, the buffer view bounds it (no allocation of 2^28 elements).
  GltfBuilder b = oneTriangle();
  b.doc()["accessors"][0]["count"] = (uint64_t(1) << 28);
  writeFile(dir / "count.gltf", b.str());
  EXPECT_THAT(errorOf([&] { loadScene(dir / "count.gltf"); }),
              HasSubstr("data runs past the end of buffer view"));
}

TEST(InputLimits, EmptyTextureFileIsReportedAsEmptyNotMissing) {
  TempDir dir;
  GltfBuilder b = oneTriangle();
  b.doc()["meshes"][0]["primitives"][0]["material"] = 0;
  b.doc()["materials"] = {{{"pbrMetallicRoughness", {{"baseColorTexture", {{"index", 0}}}}}}};
  b.doc()["textures"] = {{{"source", 0}}};
  b.doc()["images"] = {{{"uri", "empty.png"}}};
  writeFile(dir / "tex.gltf", b.str());
  writeFile(dir / "empty.png", "");
  std::string msg = errorOf([&] { loadScene(dir / "tex.gltf"); });
  EXPECT_THAT(msg, HasSubstr("tex.gltf: images[0].uri: texture file is empty (0 bytes)"));
  EXPECT_THAT(msg, Not(HasSubstr("not found")));
}

// An RGBA PNG whose IHDR is rewritten: width, height and colour type (the CRC recomputed).
std::string patchedPng(const std::vector<uint8_t>& rgbaPng, uint32_t width, uint32_t height,
                       uint8_t colorType) {
  std::vector<uint8_t> png = rgbaPng;
  // IHDR data starts after the 8-byte signature, 4-byte length and 4-byte type.
  auto put = [&](size_t at, uint32_t v) {
    for (int i = 0; i < 4; ++i) png[at + i] = uint8_t(v >> (24 - 8 * i));
  };
  put(16, width);
  put(20, height);
  png[25] = colorType;
  uint32_t crc = ~0u;  // over type + 13 data bytes
  for (size_t i = 12; i < 12 + 4 + 13; ++i) {
    crc ^= png[i];
    for (int k = 0; k < 8; ++k) crc = (crc >> 1) ^ (0xedb88320u & (0u - (crc & 1u)));
  }
  put(29, ~crc);
  return std::string(png.begin(), png.end());
}

// A PNG that claims width x height but holds one pixel's data.
std::string pngClaiming(uint32_t width, uint32_t height) {
  return patchedPng(encodePng(1, 1, {0, 0, 0, 255}), width, height, 6);
}

TEST(InputLimits, PngClaimingAHugeSizeIsRefusedBeforeAllocating) {
  TempDir dir;
  writeFile(dir / "huge.png", pngClaiming(60000, 60000));
  std::string msg = errorOf([&] { loadImage(dir / "huge.png"); });
  EXPECT_THAT(msg, HasSubstr("huge.png: image claims 60000x60000"));
  EXPECT_THAT(msg, HasSubstr("the limit is 16384 per side"));
  // The same file as a glTF texture.
  GltfBuilder b = oneTriangle();
  b.doc()["meshes"][0]["primitives"][0]["material"] = 0;
  b.doc()["materials"] = {{{"pbrMetallicRoughness", {{"baseColorTexture", {{"index", 0}}}}}}};
  b.doc()["textures"] = {{{"source", 0}}};
  b.doc()["images"] = {{{"uri", "huge.png"}}};
  writeFile(dir / "tex.gltf", b.str());
  EXPECT_THAT(errorOf([&] { loadScene(dir / "tex.gltf"); }),
              HasSubstr("tex.gltf: images[0]: image claims 60000x60000"));
  writeFile(dir / "empty.png", "");
  EXPECT_THAT(errorOf([&] { loadImage(dir / "empty.png"); }),
              HasSubstr("empty.png: image file is empty (0 bytes)"));
}

TEST(InputLimits, ExrClaimingAHugeSizeIsRefusedBeforeAllocating) {
  TempDir dir;
  saveImage(dir / "small.exr", Image{2, 2, 3, std::vector<float>(12, 0.5f)});
  std::ifstream in(dir / "small.exr", std::ios::binary);
  std::string bytes((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
  // dataWindow and displayWindow are box2i: name, type, size (16), then xMin yMin xMax yMax.
  for (const char* name : {"dataWindow", "displayWindow"}) {
    std::string key = std::string(name) + '\0' + "box2i" + '\0';
    size_t at = bytes.find(key);
    ASSERT_NE(at, std::string::npos) << name;
    // 100000 wide, 2 high: the line offset table stays the size the file holds.
    int32_t box[4] = {0, 0, 99999, 1};
    std::memcpy(&bytes[at + key.size() + 4], box, sizeof box);
  }
  writeFile(dir / "huge.exr", bytes);
  std::string msg = errorOf([&] { loadImage(dir / "huge.exr"); });
  EXPECT_THAT(msg, HasSubstr("huge.exr: image claims 100000x2"));
  writeFile(dir / "env.exr", bytes);
  EXPECT_THAT(errorOf([&] { loadEnvironmentMap(dir / "env.exr"); }),
              HasSubstr("env.exr: environment map: image claims 100000x2"));
}

TEST(InputLimits, GreyAlphaPngReadsAsGreyGreyGreyAlpha) {
  TempDir dir;
  auto file = dir / "ga.png";
  // One RGBA pixel's row is four bytes, the same as two grey+alpha pixels: rewrite the header
  // to 2x1 grey+alpha (colour type 4) and the data reads as (0.2, 1), (0.8, 0.4).
  writeFile(file, patchedPng(encodePng(1, 1, {51, 255, 204, 102}), 2, 1, 4));
  Image image = loadImage(file);
  ASSERT_EQ(image.channels, 4u);
  ASSERT_EQ(image.pixels.size(), 8u);
  EXPECT_NEAR(image.pixels[0], 0.2f, 1e-3f);
  EXPECT_NEAR(image.pixels[1], 0.2f, 1e-3f);
  EXPECT_NEAR(image.pixels[2], 0.2f, 1e-3f);
  EXPECT_NEAR(image.pixels[3], 1.0f, 1e-3f);
  EXPECT_NEAR(image.pixels[4], 0.8f, 1e-3f);
  EXPECT_NEAR(image.pixels[6], 0.8f, 1e-3f);
  EXPECT_NEAR(image.pixels[7], 0.4f, 1e-3f);
}

// ---- Every limit at the limit and one past it (issue 31). A limit tested only far past it
// (50,000 levels, 2^60 elements) would not notice an off-by-one.

// The 1-based column of the bracket that opens level 129 when `prefix`, with `openLevels`
// arrays and objects open at its end, is followed by brackets only (all on line 1).
size_t columnOfLevel129(const std::string& prefix, size_t openLevels) {
  return prefix.size() + (129 - openLevels);
}

// The error's text, or "" when `load` succeeds.
template <typename F>
std::string messageOrEmpty(F&& load) {
  try {
    load();
  } catch (const Error& e) {
    return e.what();
  }
  return {};
}

TEST(InputLimits, SceneDescriptionNestingIsAcceptedAt128AndRefusedAt129) {
  TempDir dir;
  // The description's object is level 1, so nested(127) is 128 levels.
  auto file = sceneWith(dir, "\"description\": " + nested(127));
  EXPECT_THAT(errorOf([&] { loadScene(file); }), HasSubstr("description: expected a string"));
  file = sceneWith(dir, "\"description\": " + nested(128));
  std::string column =
      std::to_string(columnOfLevel129("{\"gltf\": \"tri.gltf\", \"description\": ", 1));
  EXPECT_THAT(errorOf([&] { loadScene(file); }),
              HasSubstr("s.scene.json:1:" + column +
                        ": JSON nesting deeper than 128 levels of arrays and objects (the limit)"));
}

TEST(InputLimits, GltfNestingIsAcceptedAt128AndRefusedAt129) {
  TempDir dir;
  std::string text = json::parse(oneTriangle().str()).dump();
  size_t node = text.find("\"nodes\":[{");
  ASSERT_NE(node, std::string::npos);
  // The document, "nodes" and the node are three levels: extras of 125 make 128.
  for (size_t extras : {125u, 126u}) {
    std::string deep = text;
    std::string insert = "\"extras\":" + nested(extras) + ",";
    deep.insert(node + 10, insert);
    writeFile(dir / "deep.gltf", deep);
    if (extras == 125) {
      EXPECT_NO_THROW(loadScene(dir / "deep.gltf")) << "128 levels";
    } else {
      std::string column = std::to_string(columnOfLevel129(deep.substr(0, node + 10 + 9), 3));
      EXPECT_THAT(errorOf([&] { loadScene(dir / "deep.gltf"); }),
                  HasSubstr("deep.gltf:1:" + column + ": JSON nesting deeper than 128 levels"));
    }
  }
}

TEST(InputLimits, GlbJsonChunkNestingIsAcceptedAt128AndRefusedAt129) {
  TempDir dir;
  for (size_t extras : {127u, 128u}) {
    std::string jsonText = "{\"asset\":{\"version\":\"2.0\"},\"extras\":" + nested(extras) + "}";
    while (jsonText.size() % 4) jsonText += ' ';
    std::string glb = "glTF";
    auto put = [&](uint32_t v) { glb.append(reinterpret_cast<const char*>(&v), 4); };
    put(2);
    put(uint32_t(12 + 8 + jsonText.size()));
    put(uint32_t(jsonText.size()));
    put(0x4E4F534Au);
    glb += jsonText;
    writeFile(dir / "deep.glb", glb);
    std::string msg = messageOrEmpty([&] { loadScene(dir / "deep.glb"); });
    if (extras == 127)
      EXPECT_THAT(msg, Not(HasSubstr("nesting"))) << "128 levels";
    else
      EXPECT_THAT(msg, HasSubstr("deep.glb:1:" +
                                 std::to_string(columnOfLevel129(
                                     "{\"asset\":{\"version\":\"2.0\"},\"extras\":", 1)) +
                                 ": JSON nesting deeper than 128 levels"));
  }
}

// The pre-check skips strings; a string may hold escaped quotes, escaped backslashes and any
// brackets, and none of them may change what counts as nesting.
TEST(InputLimits, NestingPreCheckReadsStringsWithEscapesAsText) {
  TempDir dir;
  // The strings sit in the description's array beside the nesting (a scene description has
  // no free-form string field that takes arrays). Brackets after an escaped quote are still
  // inside the string: 128 real levels pass.
  auto file = sceneWith(dir, R"("description": ["say \"[[[[{{{{\" twice", )" + nested(126) + "]");
  EXPECT_THAT(errorOf([&] { loadScene(file); }), HasSubstr("description: expected a string"));
  // A string that ends in an escaped backslash ends at the next quote: the 129 levels after
  // it are real and refused by the pre-check, at the bracket of level 129.
  std::string prefix = R"({"gltf": "tri.gltf", "description": ["C:\\", )";
  file = sceneWith(dir, R"("description": ["C:\\", )" + nested(127) + "]");
  EXPECT_THAT(errorOf([&] { loadScene(file); }),
              HasSubstr("s.scene.json:1:" + std::to_string(columnOfLevel129(prefix, 2)) +
                        ": JSON nesting deeper than 128 levels of arrays and objects (the limit)"));
  // Closing brackets inside a string close nothing: 1 + 100 levels, a string of closers, 28
  // more levels make 129.
  std::string inside =
      R"("description": )" + std::string(100, '[') + "\"" + std::string(100, ']') + R"(\"}}\\", )";
  file = sceneWith(dir, inside + nested(28) + std::string(100, ']'));
  std::string before = R"({"gltf": "tri.gltf", )" + inside;
  EXPECT_THAT(errorOf([&] { loadScene(file); }),
              HasSubstr("s.scene.json:1:" + std::to_string(columnOfLevel129(before, 101)) +
                        ": JSON nesting deeper than 128 levels"));
  // The same rules in a glTF (its own pre-check call): escapes in a node's name.
  std::string text = json::parse(oneTriangle().str()).dump();
  size_t node = text.find("\"nodes\":[{");
  ASSERT_NE(node, std::string::npos);
  text.insert(node + 10, R"("name":"a\"[[[{{{\\","extras":)" + nested(125) + ",");
  writeFile(dir / "escaped.gltf", text);
  EXPECT_NO_THROW(loadScene(dir / "escaped.gltf"));
}

TEST(InputLimits, SceneFloatsAreAcceptedUpToFltMaxAndRefusedJustAbove) {
  TempDir dir;
  // 3.4028234663852886e38 is FLT_MAX; 3.402823466385289e38 is the next double.
  auto file = sceneWith(
      dir, R"("sun": {"direction": [0, 1, 0], "radiance": [3.4028234663852886e38, 0, 0]})");
  EXPECT_NO_THROW(loadScene(file));
  file = sceneWith(dir,
                   R"("sun": {"direction": [0, 1, 0], "radiance": [-3.402823466385289e38, 0, 0]})");
  EXPECT_THAT(errorOf([&] { loadScene(file); }),
              HasSubstr("sun.radiance[0]: expected a number within float range"));
}

TEST(InputLimits, AccessorCountIsRefusedOnePastTwoToThe28) {
  TempDir dir;
  GltfBuilder b = oneTriangle();
  b.doc()["accessors"][0]["count"] = (uint64_t(1) << 28) + 1;
  writeFile(dir / "count.gltf", b.str());
  EXPECT_THAT(errorOf([&] { loadScene(dir / "count.gltf"); }),
              HasSubstr("count.gltf: accessors[0].count: 268435457 elements, more than the "
                        "268435456 an accessor may have"));
}

TEST(InputLimits, ImageSizeLimitsHoldAtTheLimitAndOnePast) {
  // At the limits: 16384 per side, 2^26 pixels, 64 channels.
  EXPECT_NO_THROW(checkImageSize("a", 16384, 4096, 4));
  EXPECT_NO_THROW(checkImageSize("a", 4096, 16384, 4));
  EXPECT_NO_THROW(checkImageSize("a", 8192, 8192, 64));
  EXPECT_NO_THROW(checkImageSize("a", 1, 1, 1));
  // One past each, and no pixels at all.
  const std::vector<std::array<int64_t, 3>> past = {
      {16385, 1, 4}, {1, 16385, 4}, {16384, 4097, 4}, {8192, 8193, 4}, {1, 1, 65}};
  for (const auto& size : past) {
    std::string claim = std::to_string(size[0]) + "x" + std::to_string(size[1]);
    EXPECT_THAT(errorOf([&] { checkImageSize("x.png", size[0], size[1], size[2]); }),
                HasSubstr("x.png: image claims " + claim))
        << claim << "x" << size[2];
  }
  const std::vector<std::array<int64_t, 3>> empty = {{0, 1, 4}, {1, 0, 4}, {1, 1, 0}};
  for (const auto& size : empty)
    EXPECT_THAT(errorOf([&] { checkImageSize("x.png", size[0], size[1], size[2]); }),
                HasSubstr("has no pixels"));
  // Through a file: a PNG whose header claims 16384x1 passes the size check (and then lacks
  // the data); 16385x1 is refused by it.
  TempDir dir;
  writeFile(dir / "side.png", pngClaiming(16384, 1));
  EXPECT_THAT(errorOf([&] { loadImage(dir / "side.png"); }), Not(HasSubstr("image claims")));
  writeFile(dir / "side.png", pngClaiming(16385, 1));
  EXPECT_THAT(errorOf([&] { loadImage(dir / "side.png"); }),
              HasSubstr("side.png: image claims 16385x1"));
}

}  // namespace
}  // namespace guidegraph::test
