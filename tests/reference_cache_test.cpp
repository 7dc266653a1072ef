// References are rendered once per distinct input and reused from the cache otherwise.
#include "reference_cache.h"

#include <fstream>

#include "guidegraph/image_io.h"
#include "test_common.h"

namespace guidegraph::test {
namespace {

class ReferenceCacheTest : public GraphTest {
 protected:
  cli::ReferenceCache cache() {
    return cli::ReferenceCache(folder, sourceDir() / "graphs/reference.json",
                               sourceDir() / "passes");
  }
  cli::ReferenceRequest request() {
    cli::ReferenceRequest r;
    r.scene = sceneFile;
    r.width = 8;
    r.height = 8;
    r.spp = 2;
    return r;
  }
  void SetUp() override {
    GraphTest::SetUp();
    folder = tempDir("references");
    // A private copy of the scene, so the test can edit it.
    auto scenes = tempDir("reference-scene");
    std::filesystem::copy(sourceDir() / "samples/scenes/cornell-box", scenes / "cornell-box");
    sceneFile = scenes / "cornell.scene.json";
    std::ofstream(sceneFile) << R"({"gltf": "cornell-box/cornell-box.gltf"})";
  }
  std::filesystem::path folder, sceneFile;
};

TEST_F(ReferenceCacheTest, ReusedWhenNothingChangedAndRerenderedWhenSomethingDid) {
  cli::ReferenceCache c = cache();
  bool rendered = false;
  std::filesystem::path first = c.ensure(device, registry, *shaders, request(), &rendered);
  EXPECT_TRUE(rendered);
  EXPECT_EQ(loadImage(first).width, 8u);
  std::filesystem::path again = c.ensure(device, registry, *shaders, request(), &rendered);
  EXPECT_FALSE(rendered) << "same inputs: the cached file is reused";
  EXPECT_EQ(first, again);

  cli::ReferenceRequest moreSamples = request();
  moreSamples.spp = 3;
  cli::ReferenceRequest otherParams = request();
  otherParams.params = {"trace.maxBounces=2"};
  cli::ReferenceRequest otherTime = request();
  otherTime.cameraTime = 0.5f;
  for (const cli::ReferenceRequest& r : {moreSamples, otherParams, otherTime}) {
    EXPECT_NE(c.key(r), c.key(request()));
    c.ensure(device, registry, *shaders, r, &rendered);
    EXPECT_TRUE(rendered);
  }
  // Editing the scene changes the key too.
  std::string before = c.key(request());
  std::ofstream(sceneFile)
      << R"({"gltf": "cornell-box/cornell-box.gltf", "materialOverrides": [{"name": "*", "roughness": 0.5}]})";
  EXPECT_NE(c.key(request()), before);
}

// The key covers the shaders the reference graph compiles (passes/common/ and its passes'
// folders), not the folders of passes it never runs.
TEST_F(ReferenceCacheTest, KeyFollowsOnlyTheReferenceGraphsShaders) {
  std::filesystem::path root = tempDir("reference-shaders");
  for (const char* f : {"common", "GuidedPathTrace", "Reproject"})
    std::filesystem::create_directories(root / f);
  auto write = [&](const char* file, const char* text) { std::ofstream(root / file) << text; };
  write("common/math.glsl", "// 1");
  write("GuidedPathTrace/GuidedPathTrace.comp", "// 1");
  write("Reproject/Reproject.comp", "// 1");
  auto key = [&] {
    return cli::ReferenceCache(folder, sourceDir() / "graphs/reference.json", root).key(request());
  };
  std::string base = key();
  write("Reproject/Reproject.comp", "// 2");
  EXPECT_EQ(key(), base) << "Reproject is not in graphs/reference.json";
  write("GuidedPathTrace/GuidedPathTrace.comp", "// 2");
  std::string traced = key();
  EXPECT_NE(traced, base);
  write("common/math.glsl", "// 2");
  EXPECT_NE(key(), traced);
}

}  // namespace
}  // namespace guidegraph::test
