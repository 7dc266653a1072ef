#include "commands.h"

#include <unistd.h>

#include <algorithm>
#include <chrono>
#include <cstdio>
#include <fstream>
#include <numeric>

#include "guidegraph/device.h"
#include "guidegraph/error.h"
#include "guidegraph/gpu_scene.h"
#include "guidegraph/graph.h"
#include "guidegraph/image_io.h"
#include "guidegraph/registry.h"
#include "guidegraph/shader.h"

namespace guidegraph::cli {
namespace {

std::pair<uint32_t, uint32_t> parseSize(const std::string& text) {
  unsigned w = 0, h = 0;
  char extra = 0;
  if (std::sscanf(text.c_str(), "%ux%u%c", &w, &h, &extra) != 2 || w == 0 || h == 0 || w > 16384 ||
      h > 16384) {
    throw Error("--size '" + text + "': expected WxH with both in [1, 16384], e.g. 320x180");
  }
  return {w, h};
}

std::string fileFor(const std::string& output, const Texture& texture, int64_t frame) {
  std::string base = output + (frame >= 0 ? "." + std::to_string(frame) : "");
  return base + (texture.format == Format::RGBA8Unorm ? ".png" : ".exr");
}

}  // namespace

void loadPlugins(PassRegistry& registry, const CommonOptions& common) {
  for (const auto& dir : common.pluginDirs) {
    if (registry.loadPluginFolder(dir) == 0)
      throw Error(dir + ": no plugins (*.so) in this folder");
  }
  for (const auto& file : common.plugins) registry.loadPlugin(file);
  registry.loadDefaultPlugins();
}

DeviceOptions deviceOptions(const CommonOptions& common) {
  DeviceOptions options;
  options.validation = common.validate;
  options.selection = common.device;
  return options;
}

// A failed validation run must not pass silently: print what the layer said and fail.
int reportValidation(const Device& device) {
  auto messages = device.validationMessages();
  if (messages.empty()) return 0;
  for (const auto& m : messages)
    std::fprintf(stderr, "validation %s: %s\n", m.severity.c_str(), m.text.c_str());
  std::fprintf(stderr, "guidegraph: %zu validation message(s)\n", messages.size());
  return 1;
}

// --param pass.name=value, typed by the pass's parameter schema ("4" is an int for an int
// parameter, a number for a float one, text for a choice).
void applyParams(GraphDesc& desc, const std::vector<std::string>& params, PassRegistry& registry) {
  for (const std::string& p : params) {
    size_t dot = p.find('.'), eq = p.find('=');
    if (dot == std::string::npos || eq == std::string::npos || dot > eq || dot == 0 ||
        eq == dot + 1) {
      throw Error("--param '" + p + "': expected pass.name=value");
    }
    std::string pass = p.substr(0, dot), name = p.substr(dot + 1, eq - dot - 1),
                value = p.substr(eq + 1);
    Json typed = value;
    for (const GraphDesc::Pass& candidate : desc.passes) {
      if (candidate.name != pass) continue;
      if (registry.find(candidate.type) || registry.tryLoadPluginFor(candidate.type)) {
        typed = registry.find(candidate.type)->schema.parseText(name, value);
      }
    }
    desc.setParam(pass, name, typed);  // an unknown pass is reported here
  }
}

double median(std::vector<double> v) {
  if (v.empty()) return 0.0;
  std::sort(v.begin(), v.end());
  size_t n = v.size();
  return n % 2 ? v[n / 2] : 0.5 * (v[n / 2 - 1] + v[n / 2]);
}

std::string graphsDir() {
  std::filesystem::path exe = std::filesystem::read_symlink("/proc/self/exe").parent_path();
  std::filesystem::path installed = exe / ".." / "share" / "guidegraph" / "graphs";
  if (std::filesystem::is_directory(installed)) return installed.lexically_normal().string();
  return GUIDEGRAPH_SOURCE_GRAPH_DIR;
}

std::string venvPython() {
  return (std::filesystem::path(graphsDir()) / ".." / ".venv" / "bin" / "python").string();
}

std::string scriptPath(const std::string& name) {
  return (std::filesystem::path(graphsDir()) / ".." / "scripts" / name).string();
}

std::string passesDir() {
  std::filesystem::path exe = std::filesystem::read_symlink("/proc/self/exe").parent_path();
  std::filesystem::path installed = exe / ".." / "share" / "guidegraph" / "shaders";
  if (std::filesystem::is_directory(installed)) return installed.lexically_normal().string();
  return (std::filesystem::path(GUIDEGRAPH_SOURCE_GRAPH_DIR) / ".." / "passes")
      .lexically_normal()
      .string();
}

int render(const CommonOptions& common, const RenderOptions& options) {
  auto [width, height] = parseSize(options.size);
  GraphDesc desc = GraphDesc::load(options.graph);
  Device device(deviceOptions(common));
  PassRegistry registry;
  loadPlugins(registry, common);
  applyParams(desc, options.params, registry);
  auto shaders = ShaderLibrary::createDefault();
  std::shared_ptr<const Scene> scene;
  std::unique_ptr<GpuScene> gpuScene;
  if (!options.scene.empty()) {
    scene = std::make_shared<const Scene>(loadScene(options.scene));
    gpuScene = std::make_unique<GpuScene>(device, scene);
  }
  GraphOptions graphOptions;
  graphOptions.width = width;
  graphOptions.height = height;
  graphOptions.seed = options.seed;
  graphOptions.scene = gpuScene.get();
  Graph graph(device, registry, *shaders, desc, graphOptions);

  std::filesystem::path out(options.out);
  if (options.onlyOutput.empty()) std::filesystem::create_directories(out);
  bool terminal = isatty(STDERR_FILENO);
  std::vector<std::vector<double>> passMs(graph.executionOrder().size());
  std::vector<double> frameMs;
  auto start = std::chrono::steady_clock::now();
  for (uint32_t f = 0; f < options.frames; ++f) {
    if (scene && options.animate) graph.setCamera(scene->cameraAt(float(f) / options.fps));
    graph.execute();
    const auto& timings = graph.lastTimings();
    for (size_t i = 0; i < timings.size(); ++i) passMs[i].push_back(timings[i].ms);
    frameMs.push_back(graph.lastFrameMs());
    if (options.saveEvery && (f + 1) % options.saveEvery == 0) {
      for (const std::string& o : graph.outputs()) {
        Texture& t = graph.texture(o);
        saveTexture(device, t, out / fileFor(o, t, f));
      }
    }
    if (terminal) {
      double elapsed =
          std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
      double eta = elapsed / (f + 1) * (options.frames - f - 1);
      int filled = int(30.0 * (f + 1) / options.frames);
      std::fprintf(stderr, "\r[%-30s] frame %u/%u  %.1f ms GPU  %.1f s elapsed  ETA %.1f s   ",
                   std::string(size_t(filled), '#').c_str(), f + 1, options.frames,
                   graph.lastFrameMs(), elapsed, eta);
    }
  }
  if (terminal) std::fprintf(stderr, "\n");
  if (!options.onlyOutput.empty()) {
    saveTexture(device, graph.texture(options.onlyOutput), options.onlyOutputFile);
    std::printf("reference of %s: %u spp at %ux%u on %s -> %s\n", options.scene.c_str(),
                options.frames, width, height, device.name().c_str(),
                options.onlyOutputFile.c_str());
    return reportValidation(device);
  }
  for (const std::string& o : graph.outputs()) {
    Texture& t = graph.texture(o);
    saveTexture(device, t, out / fileFor(o, t, -1));
  }

  Json timings;
  timings["device"] = device.name();
  timings["graph"] = options.graph;
  timings["size"] = {width, height};
  timings["frames"] = options.frames;
  timings["frame_median_ms"] = median(frameMs);
  Json passes = Json::array();
  auto order = graph.executionOrder();
  for (size_t i = 0; i < order.size(); ++i) {
    const auto& v = passMs[i];
    passes.push_back(
        {{"name", order[i]},
         {"median_ms", median(v)},
         {"mean_ms", v.empty() ? 0.0 : std::accumulate(v.begin(), v.end(), 0.0) / double(v.size())},
         {"per_frame_ms", v}});
  }
  timings["passes"] = passes;
  std::ofstream(out / "timings.json") << timings.dump(2) << "\n";
  std::printf("rendered %u frame(s) of %s at %ux%u on %s: %.3f ms median GPU frame -> %s\n",
              options.frames, options.graph.c_str(), width, height, device.name().c_str(),
              median(frameMs), out.string().c_str());
  return reportValidation(device);
}

int graph(const CommonOptions& common, const std::string& file, const std::string& size, bool dot) {
  auto [width, height] = parseSize(size);
  GraphDesc desc = GraphDesc::load(file);
  Device device(deviceOptions(common));
  PassRegistry registry;
  loadPlugins(registry, common);
  auto shaders = ShaderLibrary::createDefault();
  GraphOptions options;
  options.width = width;
  options.height = height;
  Graph graph(device, registry, *shaders, desc, options);
  if (dot) {
    std::fputs(graph.dot().c_str(), stdout);
    return reportValidation(device);
  }
  std::printf("graph %s: valid\norder:", file.c_str());
  for (const auto& name : graph.executionOrder()) std::printf(" %s", name.c_str());
  std::printf("\n");
  auto culled = graph.culledPasses();
  if (!culled.empty()) {
    std::printf("culled (feed no output):");
    for (const auto& name : culled) std::printf(" %s", name.c_str());
    std::printf("\n");
  }
  MemoryReport m = graph.memory();
  std::printf(
      "memory at %ux%u: %.2f MiB without aliasing, %.2f MiB with (%u transient textures in %u "
      "slots)\n",
      width, height, double(m.bytesWithoutAliasing) / (1 << 20),
      double(m.bytesWithAliasing) / (1 << 20), m.transientTextures, m.aliasSlots);
  return reportValidation(device);
}

int passes(const CommonOptions& common, bool markdown) {
  PassRegistry registry;
  loadPlugins(registry, common);
  if (markdown) {
    std::fputs(passReferenceMarkdown(registry).c_str(), stdout);
    return 0;
  }
  for (const PassInfo* info : registry.all()) {
    std::unique_ptr<RenderPass> pass = registry.create(info->type, info->type, Json::object());
    Reflection reflection;
    pass->reflect(reflection);
    std::printf("%s  (%s)\n  %s\n", info->type.c_str(), info->origin.c_str(),
                info->description.c_str());
    for (const PortDesc& p : reflection.ports()) {
      const char* dir = p.direction == PortDirection::Input    ? "in "
                        : p.direction == PortDirection::Output ? "out"
                                                               : "int";
      std::printf(
          "  %s %-14s %-9s %s\n", dir, p.name.c_str(),
          p.kind == ResourceKind::Buffer ? "buffer" : std::string(formatName(p.format)).c_str(),
          p.doc.c_str());
    }
    for (const ParamDesc& p : info->schema.params()) {
      std::printf("  param %-12s %-6s = %-10s %s\n", p.name.c_str(),
                  std::string(paramTypeName(p.type)).c_str(), p.defaultValue.dump().c_str(),
                  p.doc.c_str());
    }
  }
  return 0;
}

}  // namespace guidegraph::cli
