// Converged references, rendered once and kept in a cache folder under the hash of everything
// that made them: scene files, graph, parameters, size, samples, seed, camera time and the
// renderer's shader sources. A changed input gives a new key, hence a new render.
#pragma once

#include <cstdint>
#include <filesystem>
#include <string>
#include <vector>

namespace guidegraph {
class Device;
class PassRegistry;
class ShaderLibrary;
}  // namespace guidegraph

namespace guidegraph::cli {

// The reference graph's converged image (graphs/reference.json): what ReferenceCache stores
// and what `guidegraph reference` saves; named here once for both.
inline constexpr const char* kReferenceOutput = "accumulate.output";

struct ReferenceRequest {
  std::filesystem::path scene;
  uint32_t width = 320;
  uint32_t height = 180;
  uint32_t spp = 1024;
  uint32_t seed = 0x5eed;
  float cameraTime = 0.0f;          // along the scene's camera path (0 for a static camera)
  std::vector<std::string> params;  // "pass.name=value" overrides of the reference graph
};

class ReferenceCache {
 public:
  // `graph` is the reference graph (graphs/reference.json); `shaderRoot` the passes/ folder
  // whose sources are part of the key.
  ReferenceCache(std::filesystem::path folder, std::filesystem::path graph,
                 std::filesystem::path shaderRoot);

  // The cache key: a hex hash of every input of the render.
  std::string key(const ReferenceRequest& request) const;
  std::filesystem::path path(const ReferenceRequest& request) const;
  // The reference's EXR, rendered now if the cache has none for this key.
  std::filesystem::path ensure(Device& device, PassRegistry& registry, ShaderLibrary& shaders,
                               const ReferenceRequest& request, bool* rendered = nullptr);

  // $GUIDEGRAPH_REFERENCE_DIR, else <cache dir>/references.
  static std::filesystem::path defaultFolder();

 private:
  std::filesystem::path folder_, graph_, shaderRoot_;
  std::string shaderHash_;
};

}  // namespace guidegraph::cli
