// Replays tests/fuzz/regressions/: inputs that once crashed or misled a parser (issue 13) and
// any crash the fuzzers (scripts/fuzz.sh) find later. Each must load, or fail with a
// guidegraph::Error whose message names the file; nothing else may escape.
#include <fstream>

#include "guidegraph/image_io.h"
#include "guidegraph/scene.h"
#include "test_common.h"

namespace guidegraph::test {
namespace {

using ::testing::HasSubstr;

std::vector<std::filesystem::path> regressions(const std::string& kind) {
  std::vector<std::filesystem::path> files;
  for (const auto& entry :
       std::filesystem::directory_iterator(sourceDir() / "tests" / "fuzz" / "regressions" / kind))
    files.push_back(entry.path());
  std::sort(files.begin(), files.end());
  return files;
}

std::string readAll(const std::filesystem::path& file) {
  std::ifstream in(file, std::ios::binary);
  return {std::istreambuf_iterator<char>(in), std::istreambuf_iterator<char>()};
}

// Runs `load`; an Error must name `label` (any other exception fails the test, a crash the
// run). Returns whether it threw.
template <typename F>
bool loadsOrNamesTheFile(const std::string& label, F&& load) {
  try {
    load();
  } catch (const Error& e) {
    EXPECT_THAT(std::string(e.what()), HasSubstr(label));
    return true;
  }
  return false;
}

TEST(FuzzRegressions, GraphFiles) {
  auto files = regressions("graph");
  ASSERT_GE(files.size(), 3u);
  for (const auto& file : files) {
    std::string name = file.filename().string();
    EXPECT_TRUE(loadsOrNamesTheFile(name, [&] { GraphDesc::parse(readAll(file), name); }))
        << name << " is expected to be refused";
  }
}

TEST(FuzzRegressions, SceneDescriptions) {
  auto files = regressions("scene");
  ASSERT_GE(files.size(), 3u);
  // Beside the shipped scenes' folders, as the fuzzer loads them.
  auto dir = tempDir("fuzz-regressions-scene");
  for (const auto& entry : std::filesystem::directory_iterator(sourceDir() / "samples/scenes")) {
    if (entry.is_directory())
      std::filesystem::create_directory_symlink(entry.path(), dir / entry.path().filename());
  }
  for (const auto& file : files) {
    auto copy = dir / file.filename();
    std::filesystem::copy_file(file, copy);
    LoadOptions options;
    options.loadTextures = false;
    EXPECT_TRUE(loadsOrNamesTheFile(copy.filename().string(), [&] { loadScene(copy, options); }))
        << file.filename() << " is expected to be refused";
  }
}

TEST(FuzzRegressions, GltfFiles) {
  auto files = regressions("gltf");
  ASSERT_GE(files.size(), 3u);
  for (const auto& file : files) {
    EXPECT_TRUE(loadsOrNamesTheFile(file.filename().string(), [&] { loadGltf(file); }))
        << file.filename() << " is expected to be refused";
  }
}

TEST(FuzzRegressions, Images) {
  auto files = regressions("image");
  ASSERT_GE(files.size(), 2u);
  for (const auto& file : files) {
    std::string name = file.filename().string();
    loadsOrNamesTheFile(name, [&] { loadImage(file); });
    // As a glTF texture (decoded from memory): the error names the glTF and the image.
    auto dir = tempDir("fuzz-regressions-image");
    std::filesystem::copy_file(file, dir / name, std::filesystem::copy_options::overwrite_existing);
    std::ofstream(dir / "t.gltf") << R"({"asset": {"version": "2.0"}, "images": [{"uri": ")" << name
                                  << R"("}], "textures": [{"source": 0}]})";
    loadsOrNamesTheFile("t.gltf: images[0]", [&] { loadGltf(dir / "t.gltf"); });
  }
}

}  // namespace
}  // namespace guidegraph::test
