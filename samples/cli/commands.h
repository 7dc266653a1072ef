// The guidegraph command's subcommands, callable from main and from tests.
#pragma once

#include <cstdint>
#include <filesystem>
#include <string>
#include <utility>
#include <vector>

#include "paths.h"

namespace guidegraph::cli {

struct CommonOptions {
  std::vector<std::string> plugins;
  std::vector<std::string> pluginDirs;
  bool validate = false;
  std::string device;
  std::string tracing;  // auto, bvh or ray-query (DeviceOptions::tracing)
};

struct RenderOptions {
  std::string graph;
  std::string scene;
  bool animate = false;  // follow the scene's camera path
  float fps = 30.0f;
  uint32_t frames = 1;
  std::string size = "320x180";
  uint32_t seed = 0;
  std::string out = "out";
  std::vector<std::string> params;
  uint32_t saveEvery = 0;
  // reference: write only this graph output ("pass.port") to this file.
  std::string onlyOutput;
  std::string onlyOutputFile;
  // The command as typed, recorded in timings.json.
  std::string commandLine;
};

}  // namespace guidegraph::cli
namespace guidegraph {
class Device;
class GraphDesc;
class PassRegistry;
class ShaderLibrary;
class GpuScene;
struct Scene;
struct DeviceOptions;
}  // namespace guidegraph
namespace guidegraph::cli {

// What every command shares: the device the options ask for, the plugins they name (then
// the default plugin folders), and a non-zero exit when validation said anything.
DeviceOptions deviceOptions(const CommonOptions& common);
void loadPlugins(PassRegistry& registry, const CommonOptions& common);
int reportValidation(const Device& device);

// Applies "pass.name=value" overrides, typed by each pass's parameter schema.
void applyParams(GraphDesc& desc, const std::vector<std::string>& params, PassRegistry& registry);
// Every pass of `desc` is a known type and its params fit the type's schema (what compiling the
// graph would check first; no device needed). Throws Error "<pass path>.params.<param>: ...".
void checkPassParams(const GraphDesc& desc, PassRegistry& registry);

// "WxH" with both in [1, 16384]; errors start with `what` (the option or field).
std::pair<uint32_t, uint32_t> parseSize(const std::string& text,
                                        const std::string& what = "--size");
// A comma-separated list, empty items dropped ("a,,b" is a, b).
std::vector<std::string> splitList(const std::string& text);

// Median of timings (0 for none): what every reported time is.
double median(std::vector<double> values);

// Passes a bench adds to a graph to measure it are named "bench..."; their time is not the
// graph's.
inline bool isBenchPass(const std::string& name) {
  return name.rfind("bench", 0) == 0;
}

int benchQuality(const CommonOptions& common, const std::string& specFile,
                 const std::string& outDir);
// Checks a bench-quality spec without running it: its fields, that its scenes and graphs
// exist, and that every configuration's parameters name real passes and parameters with
// valid values. Throws Error naming the spec and the field.
void checkQualitySpec(const std::filesystem::path& spec, PassRegistry& registry);
// `guidegraph bench-ceiling SPEC.json`: per scene, the variance each guiding model could remove
// at best (fitted to uniform probe samples) against what the online training reaches.
int benchCeiling(const CommonOptions& common, const std::string& specFile,
                 const std::string& outDir);
// The same check for a bench-ceiling spec.
void checkCeilingSpec(const std::filesystem::path& spec, PassRegistry& registry);

struct BenchOptions {
  std::string scenes = "cornell-box,sponza,sponza-glossy,shaderball,sliver-room";
  std::string sceneDir;
  std::string sizes = "320x180,640x360";
  int warmup = 2;
  int frames = 5;
  std::string out = "docs/results/pt-performance";
  bool guiding = true;  // also time guided graphs against graphs/pt.json
  // The guided graphs timed against pt.json, a row each: a file in graphs/, optionally with
  // overrides, "pg.json:train.rule=paper,train.window=5".
  std::vector<std::string> guided = {"pg.json"};
  // "mitsuba": also time Mitsuba 3 on each scene and size (scripts/mitsuba_peer.py) and write
  // the comparison report (docs/results/performance.md unless --out is given).
  std::string peer;
  uint32_t peerSpp = 1;
  uint32_t peerRenders = 5;
  std::string commandLine;
};

// Median GPU time of a graph's frame and of each pass, after `warmup` untimed frames.
struct FrameTiming {
  double frameMs = 0;
  // Median CPU time the process spent per frame (every thread: lavapipe's workers are this
  // process's). On a shared CPU it counts only the cycles the frame got, where the GPU
  // timestamps (wall time on lavapipe) also count the waits for other processes.
  double cpuMs = 0;
  std::vector<std::pair<std::string, double>> passMs;
  double pass(const std::string& name) const {
    for (const auto& [p, ms] : passMs) {
      if (p == name) return ms;
    }
    return 0.0;
  }
};
FrameTiming measureGraph(Device& device, PassRegistry& registry, ShaderLibrary& shaders,
                         GpuScene& scene, const GraphDesc& desc, uint32_t w, uint32_t h, int warmup,
                         int frames);

// Each of Scene::warnings on stderr ("guidegraph: warning: FILE: ..."), so the defaults the
// loader chose (camera, white environment) and what it skipped are seen. Called once the
// scene is usable, so that a scene that fails later reports only its error.
void printSceneWarnings(const Scene& scene, const std::string& file);

int render(const CommonOptions& common, const RenderOptions& options);
int bench(const CommonOptions& common, const BenchOptions& options);
// `scene`: optional; graphs with a GBuffer need one to compile.
int graph(const CommonOptions& common, const std::string& file, const std::string& size, bool dot,
          const std::string& scene = "");
// Lists the passes, or prints docs/passes.md (markdown) or a JSON Schema ("graph" or "scene").
int passes(const CommonOptions& common, bool markdown, const std::string& jsonSchema = "");

}  // namespace guidegraph::cli
