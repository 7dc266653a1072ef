// Shared helpers for the scene tests: test scene location, temporary folders and a tiny glTF
// writer for generated test files.
#pragma once

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <cstdint>
#include <filesystem>
#include <nlohmann/json.hpp>
#include <optional>
#include <random>
#include <string>
#include <vector>

#include "guidegraph/bvh.h"
#include "guidegraph/scene.h"

namespace guidegraph::test {

// Folder with cornell-box/, sponza/, shaderball/ and hdri/ (env GUIDEGRAPH_TEST_SCENES_DIR
// overrides the path configured by CMake).
std::filesystem::path scenesDir();

// The scenes ship in samples/scenes: a missing one is a broken checkout, so fail.
#define GG_REQUIRE_SCENE(var, relative)                                           \
  const std::filesystem::path var = ::guidegraph::test::scenesDir() / (relative); \
  ASSERT_TRUE(std::filesystem::exists(var)) << "test scene missing: " << var

// A fresh folder under the system temp dir, removed again on destruction.
class TempDir {
 public:
  TempDir();
  ~TempDir();
  TempDir(const TempDir&) = delete;
  TempDir& operator=(const TempDir&) = delete;
  const std::filesystem::path& path() const { return path_; }
  std::filesystem::path operator/(const std::string& name) const { return path_ / name; }

 private:
  std::filesystem::path path_;
};

void writeFile(const std::filesystem::path& path, const std::string& contents);
std::string base64(const std::vector<uint8_t>& bytes);

// Writes an RGBA8 PNG (via a minimal stored-deflate encoder, so tests need no image library).
std::vector<uint8_t> encodePng(uint32_t width, uint32_t height, const std::vector<uint8_t>& rgba);

// Builds glTF JSON with all binary data in one base64 data-URI buffer.
class GltfBuilder {
 public:
  GltfBuilder();
  nlohmann::json& doc() { return doc_; }

  // Appends bytes (4-byte aligned) to buffer 0 and adds a view of them; returns the view.
  int addBufferView(const void* data, size_t bytes);
  // Adds a tightly packed accessor; returns its index.
  int addAccessor(const void* data, size_t bytes, int componentType, size_t count,
                  const std::string& type);
  int addFloats(const std::vector<float>& values, const std::string& type);
  int addIndicesU8(const std::vector<uint8_t>& values);
  int addIndicesU16(const std::vector<uint16_t>& values);
  int addIndicesU32(const std::vector<uint32_t>& values);
  // Appends a node and returns its index; it is also made a root of scene 0 if `root`.
  int addNode(nlohmann::json node, bool root = true);

  // The file as .gltf text, buffer 0 a data URI. Buffers the test put into doc()["buffers"]
  // follow it as buffers 1, 2, ...
  std::string str() const;
  // The same as binary glTF: buffer 0 is the BIN chunk.
  std::string glb() const;

 private:
  nlohmann::json doc_;
  std::vector<uint8_t> bin_;
};

// Uniformly distributed rays: origins in `bounds` (slightly enlarged), random directions; every
// other ray is aimed at a random point of a random triangle so many rays hit something.
std::vector<Ray> randomRays(const Scene& scene, size_t count, uint32_t seed);

// Closest hit by testing every triangle, with the same intersection routine as the BVH.
std::optional<Hit> bruteForceClosest(const Scene& scene, const Ray& ray);
bool bruteForceAny(const Scene& scene, const Ray& ray);
BvhTriangle sceneTriangle(const Scene& scene, uint32_t t);

// ---- Generated meshes for the BVH tests ------------------------------------------------------

struct TestMesh {
  std::vector<glm::vec3> positions;
  std::vector<uint32_t> indices;
  void append(const TestMesh& other);
};

// `count` long thin triangles (0.3..0.9 long, 1/300 of that wide) at random positions and
// orientations inside the unit cube: their boxes are mostly empty and overlap heavily, the
// worst case of object-split SAH.
TestMesh sliverMesh(size_t count, uint32_t seed);
// A closed UV sphere of shared vertices: many meridians, few bands, so every triangle is a
// sliver and `segments` of them meet at each pole.
TestMesh sliverSphere(glm::vec3 centre, float radius, uint32_t segments, uint32_t bands);
// A flat triangle fan of `segments` slivers round a shared centre vertex.
TestMesh sliverFan(glm::vec3 centre, glm::vec3 normal, float radius, uint32_t segments);
// The mesh as a Scene with one white diffuse material.
Scene sceneOf(const TestMesh& mesh);

}  // namespace guidegraph::test
