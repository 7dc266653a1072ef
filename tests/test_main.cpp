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

// Three materials on a 6 x 6 board of tilted quads before a wall: a wall colour, one
// alpha-masked away (alpha below its cutoff) and one emissive. No shipped scene has alpha masks.
std::shared_ptr<const Scene> maskedScreenScene() {
  Scene s;
  s.sourcePath = "masked-screen";
  Material wall;
  wall.name = "wall";
  wall.baseColorFactor = glm::vec4(0.8f, 0.3f, 0.2f, 1.0f);
  Material masked = wall;
  masked.name = "masked";
  masked.alphaMode = AlphaMode::Mask;
  masked.baseColorFactor = glm::vec4(0.1f, 0.9f, 0.1f, 0.2f);  // alpha below the cutoff
  Material lit = wall;
  lit.name = "lit";
  lit.emissiveFactor = glm::vec3(2.0f, 1.0f, 0.5f);
  s.materials = {wall, masked, lit};
  auto quad = [&](glm::vec3 corner, glm::vec3 u, glm::vec3 v, uint32_t material) {
    uint32_t base = uint32_t(s.vertices.size());
    for (glm::vec3 p : {corner, corner + u, corner + u + v, corner + v}) {
      Vertex vertex;
      vertex.position = p;
      vertex.normal = glm::normalize(glm::cross(u, v));
      s.vertices.push_back(vertex);
      s.bounds.extend(p);
    }
    s.indices.insert(s.indices.end(), {base, base + 1, base + 2, base, base + 2, base + 3});
    s.triangleMaterials.insert(s.triangleMaterials.end(), {material, material});
  };
  quad({-2, -2, -1}, {4, 0, 0}, {0, 4, 0}, 0);
  for (int i = 0; i < 6; ++i) {
    for (int j = 0; j < 6; ++j) {
      quad({-1 + 0.33f * float(i), -1 + 0.33f * float(j), 0.1f * float(i)}, {0.3f, 0, 0},
           {0, 0.3f, 0.05f}, uint32_t((i + j) % 3));
    }
  }
  s.emissiveTriangles = findEmissiveTriangles(s);
  s.camera.position = {0.3f, 0.2f, 3};
  s.camera.target = {0, 0, 0};
  s.camera.verticalFovDegrees = 45.0f;
  return std::make_shared<const Scene>(std::move(s));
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
