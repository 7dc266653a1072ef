// Shared test fixture: one validated lavapipe device per test program, passes linked directly
// (the plugin route has its own tests), and a check that no validation message appeared.
#pragma once

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <filesystem>
#include <memory>
#include <string>

#include "common/all_passes.h"
#include "guidegraph/device.h"
#include "guidegraph/error.h"
#include "guidegraph/graph.h"
#include "guidegraph/registry.h"
#include "guidegraph/scene.h"
#include "guidegraph/shader.h"

namespace guidegraph::test {

Device& sharedDevice();
std::filesystem::path sourceDir();
std::filesystem::path tempDir(const std::string& name);
// samples/scenes/<name>.scene.json, loaded.
std::shared_ptr<const Scene> providedScene(const std::string& name);
// A board of quads before a wall, a third of them alpha-masked away and a third emissive: the
// alpha-mask case for tests that compare tracing or G-buffer methods.
std::shared_ptr<const Scene> maskedScreenScene();

class GraphTest : public ::testing::Test {
 protected:
  void SetUp() override;
  void TearDown() override;

  // Compiles a graph from JSON text; `file` names it in messages.
  std::unique_ptr<Graph> makeGraph(const std::string& json, uint32_t width = 16,
                                   uint32_t height = 16, const std::string& file = "test.json");
  // The message of the guidegraph::Error that compiling `json` throws ("" if none).
  std::string compileError(const std::string& json, const std::string& file = "test.json");

  Device& device = sharedDevice();
  PassRegistry registry;
  std::unique_ptr<ShaderLibrary> shaders;
};

}  // namespace guidegraph::test
