// `guidegraph bench`: what the unguided path tracer costs on each scene. Our times are GPU
// timestamps (never host wall clock), medians over the timed frames after a warm-up; with
// `--peer mitsuba`, Mitsuba 3 renders the same scenes (scripts/mitsuba_peer.py times its
// renders in wall clock, having no GPU), and both sides' CPU time is reported beside.
#include <sys/resource.h>
#include <unistd.h>

#include <algorithm>
#include <chrono>
#include <cstdio>
#include <cstring>
#include <fstream>
#include <sstream>
#include <thread>

#include "commands.h"
#include "guidegraph/bvh.h"
#include "guidegraph/device.h"
#include "guidegraph/error.h"
#include "guidegraph/gpu_scene.h"
#include "guidegraph/graph.h"
#include "guidegraph/image_io.h"
#include "guidegraph/registry.h"
#include "guidegraph/resource.h"
#include "guidegraph/shader.h"
#include "peer_export.h"
#include "ray_bench.h"

namespace guidegraph::cli {
namespace {

// A parameter of the graph's GuidedPathTrace pass: the graph's value, else the schema default,
// so the peer renders at the depth our trace really uses.
uint32_t traceParam(const GraphDesc& desc, const PassRegistry& registry, const std::string& name) {
  for (const GraphDesc::Pass& pass : desc.passes) {
    if (pass.type != "GuidedPathTrace") continue;
    if (pass.params.contains(name)) return pass.params[name].get<uint32_t>();
    const PassInfo* info = registry.find(pass.type);
    const ParamDesc* param = info ? info->schema.find(name) : nullptr;
    if (param) return param->defaultValue.get<uint32_t>();
  }
  throw Error(desc.file + ": no GuidedPathTrace pass with a '" + name + "' parameter");
}

// The device's name and its driver's own version string ("Mesa 25.0.7 (LLVM 15.0.6)"): which
// lavapipe ran matters as much as which GPU.
std::string deviceDescription(const Device& device) {
  VkPhysicalDeviceDriverProperties driver{VK_STRUCTURE_TYPE_PHYSICAL_DEVICE_DRIVER_PROPERTIES};
  VkPhysicalDeviceProperties2 properties{VK_STRUCTURE_TYPE_PHYSICAL_DEVICE_PROPERTIES_2};
  properties.pNext = &driver;
  vkGetPhysicalDeviceProperties2(device.physicalDevice(), &properties);
  std::string info = driver.driverInfo;
  return device.name() + (info.empty() ? "" : ", " + info);
}

// User + system CPU time of the whole process so far, in ms.
double processCpuMs() {
  rusage usage{};
  getrusage(RUSAGE_SELF, &usage);
  auto ms = [](const timeval& t) { return double(t.tv_sec) * 1e3 + double(t.tv_usec) * 1e-3; };
  return ms(usage.ru_utime) + ms(usage.ru_stime);
}

// The 1-minute load average (/proc/loadavg), "?" where there is none.
std::string loadAverage() {
  std::ifstream in("/proc/loadavg");
  std::string first;
  return in >> first ? first : std::string("?");
}

std::string shellQuoted(const std::string& text) {
  std::string out = "'";
  for (char c : text) out += c == '\'' ? std::string("'\\''") : std::string(1, c);
  return out + "'";
}

// Runs scripts/mitsuba_peer.py on an export at one size, right after our frames at that size
// (never at the same time: both use every core), so that both see the same machine.
PeerResult runMitsubaPeer(const std::filesystem::path& dir, const std::string& name,
                          const std::string& size, uint32_t maxBounces, uint32_t rouletteDepth,
                          const BenchOptions& options) {
  std::string python = venvPython();
  if (!std::filesystem::exists(python))
    throw Error("--peer mitsuba: " + python +
                " does not exist: run bash scripts/setup-python.sh (it installs mitsuba)");
  std::filesystem::path result = dir / "result.json";
  std::string command =
      shellQuoted(python) + " " + shellQuoted(scriptPath("mitsuba_peer.py")) + " " +
      shellQuoted(dir.string()) + " --sizes " + size + " --spp " + std::to_string(options.peerSpp) +
      " --max-depth " + std::to_string(mitsubaMaxDepth(maxBounces)) + " --rr-depth " +
      std::to_string(mitsubaRrDepth(rouletteDepth)) + " --renders " +
      std::to_string(options.peerRenders) + " --out " + shellQuoted(result.string()) + " >&2";
  if (std::system(command.c_str()) != 0)
    throw Error("--peer mitsuba: the peer failed on " + name + " at " + size + " (" + command +
                ")");
  std::ifstream in(result);
  std::stringstream text;
  text << in.rdbuf();
  return parsePeerResult(text.str(), result.string());
}

struct PeerRow {
  std::string scene, size;
  size_t triangles = 0;
  uint32_t width = 0, height = 0;
  double oursFrameMs = 0, oursTraceMs = 0, peerMs = 0, peerWarmupS = 0;
  double cameraRays = 0, incoherentRays = 0;
  double peerCameraRays = 0, peerIncoherentRays = 0;  // Mitsuba's, at this row's size
  double bvhBuildMs = 0, peerLoadS = 0;
  double oursCpuMs = 0, peerCpuMs = 0;  // CPU time per frame and per render
  // Ours/Mitsuba in CPU time per path sample: less moved by other processes than wall time.
  double cpuRatio(uint32_t spp) const { return oursCpuMs > 0 ? peerCpuMs / spp / oursCpuMs : 0.0; }
  double oursSamples() const { return double(width) * height / (oursFrameMs * 1e-3); }
  double peerSamples(uint32_t spp) const { return double(width) * height * spp / (peerMs * 1e-3); }
};

// The peer's sections of the report, its CSV (<out>-peer.csv) and plot (<out>.png).
std::string peerReport(const std::vector<PeerRow>& rows, const PeerResult& peer,
                       const BenchOptions& options, uint32_t maxBounces, uint32_t rouletteDepth,
                       const std::string& deviceName, const std::filesystem::path& out) {
  const uint32_t spp = options.peerSpp;
  std::ostringstream md, csv;
  char line[512];
  md << "## Ours against Mitsuba 3\n\nThe same scene files, image size, path depth and lights. "
     << "**Ours**: `graphs/pt.json` on " << deviceName
     << ", 1 path sample per pixel per frame, the median GPU frame time (every pass: G-buffer, "
     << "trace, tone map). **Mitsuba**: " << peer.renderer << " `" << peer.variant
     << "` on the same CPU, `path` integrator, max_depth " << peer.maxDepth << " (our maxBounces "
     << maxBounces << " + 1: Mitsuba counts segments from the camera), rr_depth " << peer.rrDepth
     << " (our rouletteDepth " << rouletteDepth << " + 1), " << spp
     << " spp per render, box filter; the median of " << options.peerRenders
     << " renders after one warm-up render that JIT-compiles the kernels, run at each size "
        "right after our frames at that size. Mitsuba's time is the "
     << "render only (mi.render until the image is evaluated): not the scene load ("
     << "BVH build) nor the compilation. Path samples/s = pixels x spp / seconds. Textures, normal "
     << "maps and alpha masks are not exported (the Sponzas have none: one grey material) and "
     << "the sun is a directional light (docs/benchmarks.md lists every approximation).\n\n"
     << "The last three columns are CPU time (user + system, all threads of each process): "
        "ours per frame, Mitsuba's per render, and the ratio of path samples per CPU second. "
        "On a shared machine it counts only the cycles each renderer got, so it is the steadier "
        "ratio when the load average above is well over the core count; wall time stays the "
        "headline.\n\n"
     << "| scene | triangles | size | ours frame ms | ours M samples/s | Mitsuba render ms | "
        "Mitsuba M samples/s | Ours/Mitsuba | ours CPU ms | Mitsuba CPU ms | Ours/Mitsuba (CPU) "
        "|\n|---|---|---|---|---|---|---|---|---|---|---|\n";
  csv << "scene,triangles,size,pixels,ours_frame_ms,ours_trace_ms,ours_samples_s,mitsuba_ms,"
         "mitsuba_warmup_s,mitsuba_samples_s,ratio,camera_mrays_s,incoherent_mrays_s,ours_cpu_ms,"
         "mitsuba_cpu_ms,cpu_ratio,mitsuba_camera_mrays_s,mitsuba_incoherent_mrays_s\n";
  for (const PeerRow& r : rows) {
    double ratio = r.oursSamples() / r.peerSamples(spp);
    std::snprintf(line, sizeof line,
                  "| %s | %zu | %s | %.1f | %.3f | %.1f | %.3f | **%.3f** | %.1f | %.1f | %.3f |\n",
                  r.scene.c_str(), r.triangles, r.size.c_str(), r.oursFrameMs,
                  r.oursSamples() * 1e-6, r.peerMs, r.peerSamples(spp) * 1e-6, ratio, r.oursCpuMs,
                  r.peerCpuMs, r.cpuRatio(spp));
    md << line;
    std::snprintf(line, sizeof line,
                  "%s,%zu,%s,%u,%.4f,%.4f,%.1f,%.4f,%.3f,%.1f,%.5f,%.4f,%.4f,%.3f,%.3f,%.5f,%.4f,"
                  "%.4f\n",
                  r.scene.c_str(), r.triangles, r.size.c_str(), r.width * r.height, r.oursFrameMs,
                  r.oursTraceMs, r.oursSamples(), r.peerMs, r.peerWarmupS, r.peerSamples(spp),
                  ratio, r.cameraRays * 1e-6, r.incoherentRays * 1e-6, r.oursCpuMs, r.peerCpuMs,
                  r.cpuRatio(spp), r.peerCameraRays * 1e-6, r.peerIncoherentRays * 1e-6);
    csv << line;
  }
  std::vector<std::string> sizes = splitList(options.sizes);
  if (sizes.size() > 1) {
    md << "\n## Cost against pixel count\n\nNanoseconds per path sample (frame or render time "
          "over pixels x spp): flat means the cost grows linearly with the pixel count; falling "
          "means a fixed cost per frame (dispatch, G-buffer raster setup) is spread thinner.\n\n"
       << "| scene | size | pixels | ours ns/sample | Mitsuba ns/sample |\n|---|---|---|---|---|\n";
    for (const PeerRow& r : rows) {
      std::snprintf(line, sizeof line, "| %s | %s | %u | %.0f | %.0f |\n", r.scene.c_str(),
                    r.size.c_str(), r.width * r.height, 1e9 / r.oursSamples(),
                    1e9 / r.peerSamples(spp));
      md << line;
    }
  }
  // The triangle-count table at one size, 320x180 where it was measured.
  std::string at = std::find(sizes.begin(), sizes.end(), "320x180") != sizes.end()
                       ? std::string("320x180")
                       : sizes.front();
  std::vector<PeerRow> bySize;
  for (const PeerRow& r : rows) {
    if (r.size == at) bySize.push_back(r);
  }
  std::stable_sort(bySize.begin(), bySize.end(),
                   [](const PeerRow& a, const PeerRow& b) { return a.triangles < b.triangles; });
  md << "\n## Cost against triangle count (" << at
     << ")\n\nThe scenes by triangle count. Their lights and materials differ too, so read this "
        "with the rays/s columns (one closest-hit ray per pixel, then one random ray from each "
        "hit, at 320x180), which depend on the geometry alone. Mitsuba's scene load (PLY read and "
        "BVH build, untimed above) stands beside our BVH build.\n\n"
     << "Mitsuba's rays are the same two batches traced by `scene.ray_intersect` alone (its "
        "Embree BVH)"
     << (at != "320x180" ? ", at " + at + " (ours at 320x180)" : std::string()) << ".\n\n"
     << "| scene | triangles | ours ns/sample | Mitsuba ns/sample | Ours/Mitsuba | camera Mrays/s, "
        "ours | Mitsuba | incoherent Mrays/s, ours | Mitsuba | our BVH build ms | Mitsuba scene "
        "load ms |\n|---|---|---|---|---|---|---|---|---|---|---|\n";
  for (const PeerRow& r : bySize) {
    std::snprintf(line, sizeof line,
                  "| %s | %zu | %.0f | %.0f | %.3f | %.3f | %.3f | %.3f | %.3f | %.1f | %.0f |\n",
                  r.scene.c_str(), r.triangles, 1e9 / r.oursSamples(), 1e9 / r.peerSamples(spp),
                  r.oursSamples() / r.peerSamples(spp), r.cameraRays * 1e-6,
                  r.peerCameraRays * 1e-6, r.incoherentRays * 1e-6, r.peerIncoherentRays * 1e-6,
                  r.bvhBuildMs, r.peerLoadS * 1e3);
    md << line;
  }
  std::string csvFile = out.string() + "-peer.csv";
  writeFileAtomically(csvFile, csv.str());
  std::string python = venvPython();
  std::string command = shellQuoted(python) + " " + shellQuoted(scriptPath("plot_performance.py")) +
                        " " + shellQuoted(csvFile) + " " + shellQuoted(out.string() + ".png") +
                        " >&2";
  if (std::system(command.c_str()) == 0) {
    md << "\n![path samples/s against pixels and triangles, ours and Mitsuba's]("
       << out.filename().string() << ".png)\n";
  } else {
    md << "\n(The plot needs the project's Python environment: bash scripts/setup-python.sh.)\n";
  }
  md << "\n";
  return md.str();
}

// The G-buffer alone, by one method: what "auto" in GBuffer chooses between.
GraphDesc gbufferGraph(const std::string& method) {
  return GraphDesc::parse(R"({"passes": {"gbuffer": {"type": "GBuffer", "params": {"method": ")" +
                              method + R"("}}}, "outputs": ["gbuffer.posW"]})",
                          "gbuffer-" + method + ".json");
}

// A graph whose frames are timed one by one: the medians of the timed ones.
class TimedGraph {
 public:
  TimedGraph(Device& device, PassRegistry& registry, ShaderLibrary& shaders, GpuScene& scene,
             const GraphDesc& desc, uint32_t w, uint32_t h)
      : graph_(device, registry, shaders, desc,
               GraphOptions{.width = w, .height = h, .scene = &scene}),
        passes_(graph_.executionOrder().size()) {}

  // One frame; a timed one counts toward the medians.
  void run(bool timed) {
    double cpuBefore = processCpuMs();
    graph_.execute();
    if (!timed) return;
    cpu_.push_back(processCpuMs() - cpuBefore);
    frame_.push_back(graph_.lastFrameMs());
    for (size_t i = 0; i < passes_.size(); ++i) passes_[i].push_back(graph_.lastTimings()[i].ms);
  }
  double lastFrameMs() const { return graph_.lastFrameMs(); }

  FrameTiming timing() const {
    FrameTiming t;
    t.frameMs = median(frame_);
    t.cpuMs = median(cpu_);
    auto order = graph_.executionOrder();
    for (size_t i = 0; i < order.size(); ++i) t.passMs.push_back({order[i], median(passes_[i])});
    return t;
  }

 private:
  Graph graph_;
  std::vector<double> frame_, cpu_;
  std::vector<std::vector<double>> passes_;
};

struct PairedTiming {
  FrameTiming unguided, guided;
  double ratio = 0;  // the median of guided / unguided over frames timed back to back
};

// A guided graph against its unguided twin with their timed frames interleaved, so that what
// else the machine does at the time weighs on both alike; the guided one first runs
// `trainingFrames` more, since how often its lobes are sampled changes the trace's cost.
PairedTiming measurePair(Device& device, PassRegistry& registry, ShaderLibrary& shaders,
                         GpuScene& scene, const GraphDesc& unguidedDesc,
                         const GraphDesc& guidedDesc, uint32_t w, uint32_t h, int warmup,
                         int trainingFrames, int frames) {
  TimedGraph unguided(device, registry, shaders, scene, unguidedDesc, w, h);
  TimedGraph guided(device, registry, shaders, scene, guidedDesc, w, h);
  for (int f = 0; f < warmup; ++f) unguided.run(false);
  for (int f = 0; f < warmup + trainingFrames; ++f) guided.run(false);
  std::vector<double> ratios;
  for (int f = 0; f < frames; ++f) {
    unguided.run(true);
    guided.run(true);
    ratios.push_back(guided.lastFrameMs() / unguided.lastFrameMs());
  }
  return {unguided.timing(), guided.timing(), median(ratios)};
}

}  // namespace

FrameTiming measureGraph(Device& device, PassRegistry& registry, ShaderLibrary& shaders,
                         GpuScene& scene, const GraphDesc& desc, uint32_t w, uint32_t h, int warmup,
                         int frames) {
  TimedGraph graph(device, registry, shaders, scene, desc, w, h);
  for (int f = 0; f < warmup + frames; ++f) graph.run(f >= warmup);
  return graph.timing();
}

int bench(const CommonOptions& common, const BenchOptions& options) {
  Device device(deviceOptions(common));
  PassRegistry registry;
  loadPlugins(registry, common);
  auto shaders = ShaderLibrary::createDefault();
  GraphDesc graph = GraphDesc::load(graphsDir() + "/pt.json");
  // Each guided row's graph, its overrides applied (checked before any scene loads).
  std::vector<std::pair<std::string, GraphDesc>> guidedGraphs;
  for (const std::string& spec : options.guided) {
    if (!options.guiding) break;
    size_t colon = spec.find(':');
    std::string file = spec.substr(0, colon);
    if (file.empty() || file.find('/') != std::string::npos)
      throw Error("--guided '" + spec + "': expected a file in graphs/, such as pg.json");
    try {
      GraphDesc desc = GraphDesc::load(graphsDir() + "/" + file);
      if (colon != std::string::npos)
        applyParams(desc, splitList(spec.substr(colon + 1)), registry);
      checkPassParams(desc, registry);
      guidedGraphs.emplace_back(spec, std::move(desc));
    } catch (const Error& e) {
      throw Error("--guided '" + spec + "': " + e.what());
    }
  }
  std::vector<std::string> sizes = splitList(options.sizes);
  const bool peer = !options.peer.empty();
  if (peer && options.peer != "mitsuba")
    throw Error("--peer '" + options.peer + "': the only peer is 'mitsuba'");

  const uint32_t maxBounces = traceParam(graph, registry, "maxBounces");
  const uint32_t rouletteDepth = traceParam(graph, registry, "rouletteDepth");
  const std::string loadAtStart = loadAverage();

  std::ostringstream md, csv;
  md << (peer ? "# Performance: our path tracer against Mitsuba 3, rays, and scaling\n\n"
              : "# Unguided path tracer: cost per scene\n\n")
     << "Device: " << (peer ? deviceDescription(device) : device.name())
     << ". GPU timestamps, median of " << options.frames << " frames after " << options.warmup
     << " warm-up frames; graph `graphs/pt.json` (1 spp, "
     << "maxBounces " << maxBounces << ").\n\nRegenerate with:\n\n```\n"
     << options.commandLine << "\n```\n\n";
  if (peer) {
    // The CPU is both renderers' device: whatever else runs on it is in both numbers.
    md << std::thread::hardware_concurrency() << " CPU threads; 1-minute load average "
       << loadAtStart << " when the bench started, "
       << "@LOAD_AT_END@"
       << " when it ended.\n\n";
  }
  csv << "scene,triangles,bvh_build_ms,size,frame_ms,gbuffer_ms,trace_ms,tonemap_ms,camera_mrays_s,"
         "incoherent_mrays_s\n";
  std::ostringstream frames, rays, permutations, guiding;
  guiding << "| scene | size | guided graph | pt frame ms | pg frame ms | PG/PT | pg trace ms | "
             "reproject ms | train ms | pt trace ms |\n|---|---|---|---|---|---|---|---|---|---|\n";
  std::ostringstream guidingCsv;
  guidingCsv << "scene,size,graph,pt_frame_ms,pg_frame_ms,pg_pt,pg_trace_ms,reproject_ms,train_ms,"
                "pt_trace_ms\n";
  frames << "| scene | size | frame ms | gbuffer ms | trace ms | tonemap ms "
            "|\n|---|---|---|---|---|---|\n";
  rays << "| scene | triangles | BVH build ms | camera Mrays/s | incoherent Mrays/s "
          "|\n|---|---|---|---|---|\n";

  // The other tracing path, where the device has both: ray queries beside the BVH (or the
  // BVH beside ray queries), each on its own device.
  std::unique_ptr<Device> otherTracing;
  if (supportsRayQuery(device.physicalDevice())) {
    DeviceOptions other = deviceOptions(common);
    other.tracing = device.usesRayQuery() ? "bvh" : "ray-query";
    otherTracing = std::make_unique<Device>(other);
  }
  std::ostringstream tracing, primary, lanes;
  std::string noLanes;  // why the lane table is missing, if it is
  uint32_t subgroupSize = 0;
  tracing << "| scene | triangles | BVH camera Mrays/s | BVH incoherent Mrays/s | ray-query camera "
             "Mrays/s | ray-query incoherent Mrays/s | BVH build ms | acceleration structure "
             "build ms |\n|---|---|---|---|---|---|---|---|\n";
  primary << "| scene | triangles | size | raster ms | raycast ms | auto uses "
             "|\n|---|---|---|---|---|---|\n";

  std::vector<PeerRow> peerRows;
  PeerResult lastPeer;

  for (const std::string& name : splitList(options.scenes)) {
    std::filesystem::path file = std::filesystem::path(options.sceneDir) / (name + ".scene.json");
    auto scene = std::make_shared<const Scene>(loadScene(file));
    // The scene as Mitsuba reads it, written once per scene.
    std::filesystem::path peerDir = std::filesystem::temp_directory_path() /
                                    ("guidegraph-peer-" + std::to_string(::getpid())) / name;
    if (peer) exportPeerScene(*scene, peerDir);
    GpuScene gpu(device, scene);
    RayRates r = measureRays(device, *shaders, gpu, 320, 180, options.frames);
    // With ray queries the GpuScene builds no BVH; the column still says what one costs.
    double bvhSeconds =
        gpu.usesRayQuery() ? buildBvh(*scene).stats.buildSeconds : gpu.bvhBuildSeconds();
    rays << "| " << name << " | " << scene->triangleCount() << " | " << bvhSeconds * 1e3 << " | "
         << r.cameraRaysPerSecond * 1e-6 << " | " << r.incoherentRaysPerSecond * 1e-6 << " |\n";
    if (canMeasureLaneUse(device, gpu, &noLanes)) {
      RayLaneUse use = measureLaneUse(device, *shaders, gpu, 320, 180);
      subgroupSize = use.subgroupSize;
      char row[256];
      std::snprintf(row, sizeof row,
                    "| %s | %.1f | %.1f | %.0f%% | %.0f%% | %.1f | %.1f | %.0f%% | %.0f%% |\n",
                    name.c_str(), use.camera.nodeVisitsPerRay, use.camera.triangleTestsPerRay,
                    100 * use.camera.nodeLanesBusy, 100 * use.camera.triangleLanesBusy,
                    use.incoherent.nodeVisitsPerRay, use.incoherent.triangleTestsPerRay,
                    100 * use.incoherent.nodeLanesBusy, 100 * use.incoherent.triangleLanesBusy);
      lanes << row;
    }
    if (otherTracing) {
      GpuScene otherGpu(*otherTracing, scene);
      RayRates o = measureRays(*otherTracing, *shaders, otherGpu, 320, 180, options.frames);
      const RayRates& bvh = device.usesRayQuery() ? o : r;
      const RayRates& query = device.usesRayQuery() ? r : o;
      double asMs = (device.usesRayQuery() ? gpu : otherGpu).accelerationStructureBuildSeconds();
      char row[256];
      std::snprintf(row, sizeof row, "| %s | %zu | %.3f | %.3f | %.3f | %.3f | %.1f | %.1f |\n",
                    name.c_str(), scene->triangleCount(), bvh.cameraRaysPerSecond * 1e-6,
                    bvh.incoherentRaysPerSecond * 1e-6, query.cameraRaysPerSecond * 1e-6,
                    query.incoherentRaysPerSecond * 1e-6, bvhSeconds * 1e3, asMs * 1e3);
      tracing << row;
    }
    {
      double ms[2];
      const char* methods[2] = {"raster", "raycast"};
      for (int m = 0; m < 2; ++m) {
        ms[m] = measureGraph(device, registry, *shaders, gpu, gbufferGraph(methods[m]), 320, 180,
                             options.warmup, options.frames)
                    .frameMs;
      }
      Graph automatic(device, registry, *shaders, gbufferGraph("auto"),
                      GraphOptions{.width = 320, .height = 180, .scene = &gpu});
      // Only the rasterizing G-buffer has a depth buffer.
      bool raycast = !automatic.hasTexture("gbuffer.depth");
      char row[256];
      std::snprintf(row, sizeof row, "| %s | %zu | 320x180 | %.1f | %.1f | %s |\n", name.c_str(),
                    scene->triangleCount(), ms[0], ms[1], raycast ? "raycast" : "raster");
      primary << row;
    }
    for (const std::string& size : sizes) {
      auto [w, h] = parseSize(size, "--sizes");
      FrameTiming t = measureGraph(device, registry, *shaders, gpu, graph, w, h, options.warmup,
                                   options.frames);
      frames << "| " << name << " | " << size << " | " << t.frameMs << " | " << t.pass("gbuffer")
             << " | " << t.pass("trace") << " | " << t.pass("tonemap") << " |\n";
      csv << name << "," << scene->triangleCount() << "," << bvhSeconds * 1e3 << "," << size << ","
          << t.frameMs << "," << t.pass("gbuffer") << "," << t.pass("trace") << ","
          << t.pass("tonemap") << "," << r.cameraRaysPerSecond * 1e-6 << ","
          << r.incoherentRaysPerSecond * 1e-6 << "\n";
      std::fprintf(stderr, "bench: %s %s: %.1f ms/frame\n", name.c_str(), size.c_str(), t.frameMs);
      peerRows.push_back({name, size, scene->triangleCount(), w, h, t.frameMs, t.pass("trace"), 0,
                          0, r.cameraRaysPerSecond, r.incoherentRaysPerSecond});
      peerRows.back().bvhBuildMs = bvhSeconds * 1e3;
      peerRows.back().oursCpuMs = t.cpuMs;
      if (peer) {
        PeerResult result = runMitsubaPeer(peerDir, name, size, maxBounces, rouletteDepth, options);
        PeerRow& row = peerRows.back();
        const PeerTiming& timing = result.timings.front();
        if (timing.width != w || timing.height != h)
          throw Error("--peer mitsuba: " + name + ": asked for " + size + ", got " +
                      std::to_string(timing.width) + "x" + std::to_string(timing.height));
        row.peerMs = timing.medianSeconds * 1e3;
        row.peerWarmupS = timing.warmupSeconds;
        row.peerLoadS = result.loadSeconds;
        row.peerCpuMs = timing.cpuMedianSeconds * 1e3;
        row.peerCameraRays = timing.cameraRaysPerSecond;
        row.peerIncoherentRays = timing.incoherentRaysPerSecond;
        std::fprintf(stderr, "bench: %s %s: Mitsuba %.1f ms/render, Ours/Mitsuba %.3f\n",
                     name.c_str(), size.c_str(), row.peerMs,
                     row.oursSamples() / row.peerSamples(options.peerSpp));
        lastPeer = result;
      }
      for (const auto& [label, guided] : guidedGraphs) {
        // The guided twin in the same run, timed once its mixtures have trained (16 frames).
        PairedTiming pair = measurePair(device, registry, *shaders, gpu, graph, guided, w, h,
                                        options.warmup, 16, options.frames);
        const FrameTiming &u = pair.unguided, &g = pair.guided;
        char row[512];
        std::snprintf(row, sizeof row,
                      "| %s | %s | `%s` | %.2f | %.2f | %.3f | %.2f | %.2f | %.2f | %.2f |\n",
                      name.c_str(), size.c_str(), label.c_str(), u.frameMs, g.frameMs, pair.ratio,
                      g.pass("trace"), g.pass("reproject"), g.pass("train"), u.pass("trace"));
        guiding << row;
        guidingCsv << name << "," << size << ",\"" << label << "\"," << u.frameMs << ","
                   << g.frameMs << "," << pair.ratio << "," << g.pass("trace") << ","
                   << g.pass("reproject") << "," << g.pass("train") << "," << u.pass("trace")
                   << "\n";
        std::fprintf(stderr, "bench: %s %s %s: %.1f ms/frame\n", name.c_str(), size.c_str(),
                     label.c_str(), g.frameMs);
      }
    }
    if (peer) std::filesystem::remove_all(peerDir.parent_path());
    if (name == "cornell-box") {
      // Shader permutations: the scene's own features against every feature compiled in.
      GpuScene forced(device, scene);
      forced.setForceAllFeatures(true);
      for (GpuScene* g : {&gpu, &forced}) {
        auto start = std::chrono::steady_clock::now();
        ShaderLibrary uncached(shaders->searchPaths(), "");
        ComputeProgram program(device, uncached, "GuidedPathTrace/GuidedPathTrace.comp",
                               g->defines());
        double compileMs =
            std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - start)
                .count();
        FrameTiming t = measureGraph(device, registry, *shaders, *g, graph, 320, 180,
                                     options.warmup, options.frames);
        double trace = t.pass("trace");
        permutations << "| " << (g == &gpu ? "scene features" : "every feature forced on") << " | "
                     << g->defines().size() << " | " << compileMs << " | " << trace << " |\n";
      }
    }
  }
  std::filesystem::path out(options.out);
  if (out.has_parent_path()) std::filesystem::create_directories(out.parent_path());
  if (peer) {
    md << peerReport(peerRows, lastPeer, options, maxBounces, rouletteDepth,
                     deviceDescription(device), out);
  }
  md << "## Rays\n\nOne camera ray per pixel at 320x180 (closest hit), then one uniformly random "
        "ray from each hit point (incoherent, closest hit).\n\n"
     << rays.str();
  if (!lanes.str().empty()) {
    md << "\n## Lanes of the BVH walk\n\nThe same rays, counted (rays.comp with "
          "BVH_LANE_COUNTERS): each ray's interior node visits and triangle tests, and how much "
          "of its subgroup's lockstep work was its own. A subgroup of "
       << subgroupSize
       << " lanes steps while any lane still walks and tests as many triangles as its "
          "busiest lane, so a lane busy x% of the time runs at x% of the speed that the same "
          "steps would have one ray at a time.\n\n"
       << "| scene | camera nodes/ray | camera triangles/ray | camera node lanes busy | camera "
          "triangle lanes busy | incoherent nodes/ray | incoherent triangles/ray | incoherent "
          "node lanes busy | incoherent triangle lanes busy |\n|---|---|---|---|---|---|---|---|"
          "---|\n"
       << lanes.str();
  } else if (!noLanes.empty()) {
    md << "\nNo lane counts: " << noLanes << ".\n";
  }
  if (otherTracing) {
    md << "\n## Tracing paths\n\nThe same rays traced by the storage-buffer BVH walk and by "
          "VK_KHR_ray_query against the driver's acceleration structures (one device each; "
          "DeviceOptions::tracing, --tracing). \"auto\" uses ray queries on GPUs only.\n\n"
       << tracing.str();
  }
  md << "\n## Primary visibility\n\nThe GBuffer pass alone at 320x180, rasterized and ray "
        "cast (the same outputs); the last column is what method \"auto\" picks on this "
        "device.\n\n"
     << primary.str() << "\n## Frame time per pass\n\n"
     << frames.str();
  if (!permutations.str().empty()) {
    md << "\n## Shader permutations (Cornell box, 320x180)\n\nThe trace shader compiled with "
          "only "
          "the effects the scene has, against every effect compiled in; compile time is glslang "
          "+ driver pipeline creation without the SPIR-V cache.\n\n"
       << "| build | feature defines | compile ms | trace ms |\n|---|---|---|---|\n"
       << permutations.str();
  }
  if (options.guiding) {
    md << "\n## Guiding overhead\n\nEach guided graph (a file in `graphs/`, with the overrides "
          "after its colon) against its unguided twin `graphs/pt.json` in the same run, the "
          "guided graph timed after 16 training frames, the two graphs' timed frames "
          "interleaved. The frame and pass times are medians; PG/PT is the median of the "
          "ratios of frames timed back to back, so that what else the machine does weighs on "
          "both alike.\n\n"
       << guiding.str();
  }
  if (!guidedGraphs.empty()) writeFileAtomically(out.string() + "-guiding.csv", guidingCsv.str());
  std::string report = md.str();
  if (size_t at = report.find("@LOAD_AT_END@"); at != std::string::npos)
    report.replace(at, 13, loadAverage());
  writeFileAtomically(out.string() + ".md", report);
  writeFileAtomically(out.string() + ".csv", csv.str());

  std::fputs(report.c_str(), stdout);
  return reportValidation(device);
}

}  // namespace guidegraph::cli
