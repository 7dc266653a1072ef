#include "reference_cache.h"

#include <unistd.h>

#include <algorithm>
#include <chrono>
#include <cstdio>
#include <fstream>
#include <set>
#include <sstream>

#include "commands.h"
#include "guidegraph/device.h"
#include "guidegraph/error.h"
#include "guidegraph/gpu_scene.h"
#include "guidegraph/graph.h"
#include "guidegraph/hash.h"
#include "guidegraph/image_io.h"
#include "guidegraph/registry.h"

namespace guidegraph::cli {
namespace {

std::string fileBytes(const std::filesystem::path& file) {
  std::ifstream in(file, std::ios::binary);
  if (!in) throw Error(file.string() + ": cannot read (needed for the reference key)");
  std::ostringstream text;
  text << in.rdbuf();
  return text.str();
}

}  // namespace

ReferenceCache::ReferenceCache(std::filesystem::path folder, std::filesystem::path graph,
                               std::filesystem::path shaderRoot)
    : folder_(std::move(folder)), graph_(std::move(graph)), shaderRoot_(std::move(shaderRoot)) {
  // The shader sources the reference graph can compile, in a stable order: the shared
  // passes/common/ and the folder of each pass type it uses. A fix in the renderer
  // invalidates references; work on a pass the reference never runs does not.
  std::set<std::string> folders{"common"};
  for (const GraphDesc::Pass& p : GraphDesc::load(graph_).passes) folders.insert(p.type);
  std::vector<std::filesystem::path> sources;
  for (const auto& entry : std::filesystem::recursive_directory_iterator(shaderRoot_)) {
    std::string ext = entry.path().extension().string();
    std::string folder = std::filesystem::relative(entry.path(), shaderRoot_).begin()->string();
    if (entry.is_regular_file() && folders.count(folder) &&
        (ext == ".glsl" || ext == ".comp" || ext == ".vert" || ext == ".frag")) {
      sources.push_back(entry.path());
    }
  }
  std::sort(sources.begin(), sources.end());
  uint64_t h = fnv1a("shaders");
  for (const auto& s : sources) {
    h = fnv1a(std::filesystem::relative(s, shaderRoot_).string(), h);
    h = fnv1a(fileBytes(s), h);
  }
  shaderHash_ = hashHex(h);
}

std::filesystem::path ReferenceCache::defaultFolder() {
  if (const char* env = std::getenv("GUIDEGRAPH_REFERENCE_DIR")) return env;
  return defaultCacheDir() / "references";
}

std::string ReferenceCache::key(const ReferenceRequest& r) const {
  // The scene: its description and every file it loads (glTF with buffers, environment).
  Scene scene = loadScene(r.scene, LoadOptions{false, false});
  uint64_t h = fnv1a(fileBytes(r.scene));
  if (!scene.gltfPath.empty() && scene.gltfPath != r.scene) h = fnv1a(fileBytes(scene.gltfPath), h);
  if (scene.gltfPath.extension() == ".gltf") {
    // External .bin buffers and textures sit beside a .gltf: include the folder's files.
    std::vector<std::filesystem::path> siblings;
    for (const auto& e : std::filesystem::directory_iterator(scene.gltfPath.parent_path())) {
      if (e.is_regular_file()) siblings.push_back(e.path());
    }
    std::sort(siblings.begin(), siblings.end());
    for (const auto& s : siblings) h = fnv1a(fileBytes(s), h);
  }
  // The default environment (no file) is a constant and needs no hash.
  if (scene.environment && !scene.environment->path.empty())
    h = fnv1a(fileBytes(scene.environment->path), h);
  h = fnv1a(fileBytes(graph_), h);
  for (const std::string& p : r.params) h = fnv1a(p + ";", h);
  char numbers[160];
  std::snprintf(numbers, sizeof numbers, "%ux%u spp%u seed%u t%.6f", r.width, r.height, r.spp,
                r.seed, double(r.cameraTime));
  h = fnv1a(numbers, h);
  h = fnv1a(shaderHash_, h);
  return hashHex(h);
}

std::filesystem::path ReferenceCache::path(const ReferenceRequest& request) const {
  return folder_ / (request.scene.stem().string() + "-" + key(request) + ".exr");
}

std::filesystem::path ReferenceCache::ensure(Device& device, PassRegistry& registry,
                                             ShaderLibrary& shaders,
                                             const ReferenceRequest& request, bool* rendered) {
  std::filesystem::path file = path(request);
  if (rendered) *rendered = false;
  if (std::filesystem::is_regular_file(file)) return file;

  auto scene = std::make_shared<const Scene>(loadScene(request.scene));
  GpuScene gpu(device, scene);
  GraphDesc desc = GraphDesc::load(graph_);
  applyParams(desc, request.params, registry);
  GraphOptions options;
  options.width = request.width;
  options.height = request.height;
  options.seed = request.seed;
  options.scene = &gpu;
  Graph graph(device, registry, shaders, desc, options);
  bool terminal = isatty(STDERR_FILENO);
  auto start = std::chrono::steady_clock::now();
  for (uint32_t f = 0; f < request.spp; ++f) {
    graph.setCamera(scene->cameraAt(request.cameraTime));
    graph.execute();
    if (terminal && (f % 8 == 7 || f + 1 == request.spp)) {
      double elapsed =
          std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
      std::fprintf(stderr, "\rreference %s t=%.2f: %u/%u spp, ETA %.0f s   ",
                   request.scene.stem().c_str(), double(request.cameraTime), f + 1, request.spp,
                   elapsed / (f + 1) * (request.spp - f - 1));
    }
  }
  if (terminal) std::fprintf(stderr, "\n");
  std::filesystem::create_directories(folder_);
  // Write then rename, so an interrupted render never leaves a cache entry behind.
  std::filesystem::path temp = file;
  temp += ".partial.exr";
  saveTexture(device, graph.texture(kReferenceOutput), temp);
  std::filesystem::rename(temp, file);
  if (rendered) *rendered = true;
  return file;
}

}  // namespace guidegraph::cli
