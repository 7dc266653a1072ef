#include <unistd.h>

#include "test_common.h"
#include "test_passes.h"

namespace guidegraph::test {

Device& sharedDevice() {
  static Device device([] {
    DeviceOptions options;
    options.validation = true;
    // Hazards (a missing or too weak barrier) are validation messages, so they fail tests.
    options.synchronizationValidation = true;
    return options;
  }());
  return device;
}

std::filesystem::path sourceDir() {
  return GUIDEGRAPH_TEST_SOURCE_DIR;
}

std::shared_ptr<const Scene> providedScene(const std::string& name) {
  return std::make_shared<const Scene>(
      loadScene(sourceDir() / "samples/scenes" / (name + ".scene.json")));
}

namespace {

// This process's folder under the system temp folder; every tempDir() is inside it.
std::filesystem::path processTempDir() {
  return std::filesystem::temp_directory_path() / ("guidegraph-test-" + std::to_string(::getpid()));
}

// Removes the process's temp folder after the last test, so a run leaves nothing behind.
class RemoveTempDirs : public ::testing::Environment {
 public:
  void TearDown() override {
    std::error_code ec;
    std::filesystem::remove_all(processTempDir(), ec);
  }
};

[[maybe_unused]] ::testing::Environment* const kRemoveTempDirs =
    ::testing::AddGlobalTestEnvironment(new RemoveTempDirs);

}  // namespace

std::filesystem::path tempDir(const std::string& name) {
  auto dir = processTempDir() / name;
  std::filesystem::remove_all(dir);
  std::filesystem::create_directories(dir);
  return dir;
}

void GraphTest::SetUp() {
  registerAllPasses(registry);
  registerTestPasses(registry);
  shaders = std::make_unique<ShaderLibrary>(
      std::vector<std::filesystem::path>{sourceDir() / "passes", sourceDir() / "tests" / "shaders"},
      tempDir("cache") / "spirv");
  device.clearValidationMessages();
}

void GraphTest::TearDown() {
  for (const auto& m : device.validationMessages()) {
    ADD_FAILURE() << "validation " << m.severity << ": " << m.text;
  }
}

std::unique_ptr<Graph> GraphTest::makeGraph(const std::string& json, uint32_t width,
                                            uint32_t height, const std::string& file) {
  GraphOptions options;
  options.width = width;
  options.height = height;
  return std::make_unique<Graph>(device, registry, *shaders, GraphDesc::parse(json, file), options);
}

std::string GraphTest::compileError(const std::string& json, const std::string& file) {
  try {
    makeGraph(json, 16, 16, file);
  } catch (const Error& e) {
    return e.what();
  }
  return "";
}

}  // namespace guidegraph::test
