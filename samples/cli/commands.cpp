#include "commands.h"

#include <signal.h>
#include <unistd.h>

#include <algorithm>
#include <chrono>
#include <csignal>
#include <cstdio>
#include <fstream>
#include <numeric>
#include <set>
#include <sstream>

#include "guidegraph/device.h"
#include "guidegraph/error.h"
#include "guidegraph/gpu_scene.h"
#include "guidegraph/graph.h"
#include "guidegraph/image_io.h"
#include "guidegraph/registry.h"
#include "guidegraph/scene.h"
#include "guidegraph/shader.h"

namespace guidegraph::cli {
namespace {

// Saves one marked output of the last frame into `dir` and returns the file's name: a texture
// as <pass>.<port>[.<frame>].png (rgba8) or .exr, a buffer as its raw bytes in .bin.
std::string saveOutput(Device& device, Graph& graph, const std::string& output, int64_t frame,
                       const std::filesystem::path& dir) {
  std::string base = output + (frame >= 0 ? "." + std::to_string(frame) : "");
  if (graph.isBuffer(output)) {
    std::vector<uint8_t> bytes = readBufferBytes(device, graph.buffer(output));
    writeFileAtomically(dir / (base + ".bin"), std::string(bytes.begin(), bytes.end()));
    return base + ".bin";
  }
  Texture& texture = graph.texture(output);
  std::string name = base + (texture.format == Format::RGBA8Unorm ? ".png" : ".exr");
  saveTexture(device, texture, dir / name);
  return name;
}

}  // namespace

std::pair<uint32_t, uint32_t> parseSize(const std::string& text, const std::string& what) {
  unsigned w = 0, h = 0;
  char extra = 0;
  if (std::sscanf(text.c_str(), "%ux%u%c", &w, &h, &extra) != 2 || w == 0 || h == 0 || w > 16384 ||
      h > 16384) {
    throw Error(what + " '" + text + "': expected WxH with both in [1, 16384], e.g. 320x180");
  }
  return {w, h};
}

std::vector<std::string> splitList(const std::string& text) {
  std::vector<std::string> items;
  std::stringstream in(text);
  std::string item;
  while (std::getline(in, item, ',')) {
    if (!item.empty()) items.push_back(item);
  }
  return items;
}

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
  options.synchronizationValidation = common.validate;
  options.selection = common.device;
  options.selectionName = "--device";
  options.tracing = common.tracing;
  options.tracingName = "--tracing";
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

void checkPassParams(const GraphDesc& desc, PassRegistry& registry) {
  for (const GraphDesc::Pass& pass : desc.passes) {
    if (!registry.find(pass.type) && !registry.tryLoadPluginFor(pass.type))
      throw Error(pass.path + ".type: no pass type '" + pass.type + "'");
    registry.create(pass.type, pass.name, pass.params, pass.path + ".params");
  }
}

double median(std::vector<double> v) {
  if (v.empty()) return 0.0;
  std::sort(v.begin(), v.end());
  size_t n = v.size();
  return n % 2 ? v[n / 2] : 0.5 * (v[n / 2 - 1] + v[n / 2]);
}

namespace {

// SIGINT / SIGTERM during a render: finish the frame in progress, write what is complete and
// stop. A second signal kills as usual (SA_RESETHAND); outputs are renamed into place whole,
// so even then no truncated file carries an output's name.
volatile std::sig_atomic_t stopSignal = 0;

extern "C" void requestStop(int signal) {
  stopSignal = signal;
}

class StopOnSignal {
 public:
  StopOnSignal() {
    stopSignal = 0;
    struct sigaction action {};
    action.sa_handler = requestStop;
    // SA_RESTART: the frame in progress (fence waits, file writes) carries on undisturbed.
    action.sa_flags = SA_RESETHAND | SA_RESTART;
    sigemptyset(&action.sa_mask);
    sigaction(SIGINT, &action, &oldInt_);
    sigaction(SIGTERM, &action, &oldTerm_);
  }
  ~StopOnSignal() {
    sigaction(SIGINT, &oldInt_, nullptr);
    sigaction(SIGTERM, &oldTerm_, nullptr);
  }
  int signal() const { return stopSignal; }

 private:
  struct sigaction oldInt_ {};
  struct sigaction oldTerm_ {};
};

// --out problems are found before any frame is rendered.
std::filesystem::path checkOutFolder(const std::string& out) {
  if (out.empty()) throw Error("--out '': expected a folder name");
  std::filesystem::path path(out);
  std::error_code ec;
  if (std::filesystem::exists(path, ec) && !std::filesystem::is_directory(path, ec))
    throw Error("--out '" + out + "': exists and is not a folder");
  std::filesystem::create_directories(path, ec);
  if (ec) throw Error("--out '" + out + "': cannot create the folder: " + ec.message());
  if (::access(path.c_str(), W_OK) != 0)
    throw Error("--out '" + out + "': the folder is not writable");
  return path;
}

void checkOutFile(const std::string& file) {
  if (file.empty()) throw Error("--out '': expected a file name ending in .exr or .png");
  std::filesystem::path path(file);
  std::error_code ec;
  if (std::filesystem::is_directory(path, ec))
    throw Error("--out '" + file + "': is a folder, expected a file name");
  std::string ext = path.extension().string();
  std::transform(ext.begin(), ext.end(), ext.begin(), ::tolower);
  if (ext != ".exr" && ext != ".png")
    throw Error("--out '" + file + "': expected a file name ending in .exr or .png");
  std::filesystem::path dir = path.has_parent_path() ? path.parent_path() : ".";
  std::filesystem::create_directories(dir, ec);
  if (ec) throw Error("--out '" + file + "': cannot create its folder: " + ec.message());
  if (::access(dir.c_str(), W_OK) != 0)
    throw Error("--out '" + file + "': its folder is not writable");
}

// Image files and timings.json already in the folder, to tell apart from this run's.
std::set<std::string> existingOutputs(const std::filesystem::path& dir) {
  std::set<std::string> names;
  std::error_code ec;
  for (const auto& entry : std::filesystem::directory_iterator(dir, ec)) {
    std::string name = entry.path().filename().string();
    std::string ext = entry.path().extension().string();
    if (!name.empty() && name[0] != '.' &&
        (ext == ".exr" || ext == ".png" || name == "timings.json"))
      names.insert(name);
  }
  return names;
}

}  // namespace

void printSceneWarnings(const Scene& scene, const std::string& file) {
  for (const std::string& warning : scene.warnings)
    std::fprintf(stderr, "guidegraph: warning: %s: %s\n", file.c_str(), warning.c_str());
}

int render(const CommonOptions& common, const RenderOptions& options) {
  auto [width, height] = parseSize(options.size);
  std::filesystem::path out;
  if (options.onlyOutput.empty())
    out = checkOutFolder(options.out);
  else
    checkOutFile(options.onlyOutputFile);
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
    printSceneWarnings(*scene, options.scene);
  }
  GraphOptions graphOptions;
  graphOptions.width = width;
  graphOptions.height = height;
  graphOptions.seed = options.seed;
  graphOptions.scene = gpuScene.get();
  Graph graph(device, registry, *shaders, desc, graphOptions);

  std::set<std::string> before;
  if (options.onlyOutput.empty()) before = existingOutputs(out);
  std::set<std::string> written;
  bool terminal = isatty(STDERR_FILENO);
  std::vector<std::vector<double>> passMs(graph.executionOrder().size());
  std::vector<double> frameMs;
  auto start = std::chrono::steady_clock::now();
  StopOnSignal stop;
  uint32_t completed = 0;
  for (uint32_t f = 0; f < options.frames && !stop.signal(); ++f) {
    if (scene && options.animate) graph.setCamera(scene->cameraAt(float(f) / options.fps));
    graph.execute();
    completed = f + 1;
    const auto& timings = graph.lastTimings();
    for (size_t i = 0; i < timings.size(); ++i) passMs[i].push_back(timings[i].ms);
    frameMs.push_back(graph.lastFrameMs());
    if (options.saveEvery && (f + 1) % options.saveEvery == 0) {
      for (const std::string& o : graph.outputs())
        written.insert(saveOutput(device, graph, o, f, out));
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
  const int signal = stop.signal();
  if (signal) {
    std::fprintf(stderr, "guidegraph: %s after frame %u of %u: writing the completed frames\n",
                 signal == SIGINT ? "interrupted (SIGINT)" : "terminated (SIGTERM)", completed,
                 options.frames);
  }
  const int exitCode = signal ? 128 + signal : 0;
  if (completed == 0) return exitCode ? exitCode : 1;
  if (!options.onlyOutput.empty()) {
    saveTexture(device, graph.texture(options.onlyOutput), options.onlyOutputFile);
    std::printf("reference of %s: %u spp at %ux%u on %s -> %s\n", options.scene.c_str(), completed,
                width, height, device.name().c_str(), options.onlyOutputFile.c_str());
    int validation = reportValidation(device);
    return exitCode ? exitCode : validation;
  }
  for (const std::string& o : graph.outputs())
    written.insert(saveOutput(device, graph, o, -1, out));

  Json timings;
  timings["command"] = options.commandLine;
  timings["device"] = device.name();
  timings["tracing"] = device.usesRayQuery() ? "ray-query" : "bvh";
  timings["graph"] = options.graph;
  timings["scene"] = options.scene;
  timings["seed"] = options.seed;
  timings["size"] = {width, height};
  timings["frames"] = options.frames;
  timings["frames_completed"] = completed;
  if (signal) timings["stopped_by"] = signal == SIGINT ? "SIGINT" : "SIGTERM";
  timings["param_overrides"] = options.params;
  Json params = Json::object();
  for (const std::string& name : graph.executionOrder())
    params[name] = graph.pass(name).params().values();
  timings["params"] = params;
  written.insert("timings.json");
  timings["outputs"] = written;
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
  writeFileAtomically(out / "timings.json", timings.dump(2) + "\n");

  // Files an earlier run left that this one did not rewrite: say so rather than mix them in.
  std::vector<std::string> stale;
  for (const std::string& name : before)
    if (!written.count(name)) stale.push_back(name);
  if (!stale.empty()) {
    std::string list;
    for (size_t i = 0; i < stale.size() && i < 10; ++i) list += (i ? ", " : "") + stale[i];
    if (stale.size() > 10) list += ", ...";
    std::fprintf(stderr,
                 "guidegraph: warning: %zu file(s) in %s are from an earlier run, not this one "
                 "(timings.json lists this run's outputs): %s\n",
                 stale.size(), out.string().c_str(), list.c_str());
  }
  std::printf("rendered %u frame(s) of %s at %ux%u on %s: %.3f ms median GPU frame -> %s\n",
              completed, options.graph.c_str(), width, height, device.name().c_str(),
              median(frameMs), out.string().c_str());
  int validation = reportValidation(device);
  return exitCode ? exitCode : validation;
}

int graph(const CommonOptions& common, const std::string& file, const std::string& size, bool dot,
          const std::string& sceneFile) {
  auto [width, height] = parseSize(size);
  GraphDesc desc = GraphDesc::load(file);
  Device device(deviceOptions(common));
  PassRegistry registry;
  loadPlugins(registry, common);
  auto shaders = ShaderLibrary::createDefault();
  std::unique_ptr<GpuScene> scene;
  if (!sceneFile.empty()) {
    scene = std::make_unique<GpuScene>(device, std::make_shared<const Scene>(loadScene(sceneFile)));
    printSceneWarnings(scene->scene(), sceneFile);
  }
  GraphOptions options;
  options.width = width;
  options.height = height;
  options.scene = scene.get();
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

int passes(const CommonOptions& common, bool markdown, const std::string& jsonSchema) {
  if (jsonSchema == "scene") {
    std::printf("%s\n", sceneDescriptionJsonSchema().dump(2).c_str());
    return 0;
  }
  PassRegistry registry;
  loadPlugins(registry, common);
  if (jsonSchema == "graph") {
    std::printf("%s\n", graphJsonSchema(registry).dump(2).c_str());
    return 0;
  }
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
