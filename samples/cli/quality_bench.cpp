// `guidegraph bench-quality SPEC.json`: what accuracy costs in time. For each scene and
// configuration of the spec: GPU time per pass (medians), the error of every 1-spp frame and
// of the accumulated mean against a cached converged reference, equal-time errors, a moving
// camera scored against one reference per frame, side-by-side images, and plots.
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <fstream>
#include <limits>
#include <map>
#include <optional>
#include <sstream>

#include "ErrorMeasure/error_measure.h"
#include "commands.h"
#include "common/all_passes.h"
#include "efficiency.h"
#include "guidegraph/device.h"
#include "guidegraph/error.h"
#include "guidegraph/gpu_scene.h"
#include "guidegraph/graph.h"
#include "guidegraph/image_io.h"
#include "guidegraph/registry.h"
#include "guidegraph/resource.h"
#include "measurement.h"
#include "quality_spec.h"
#include "reference_cache.h"

namespace guidegraph::cli {
namespace {

// The configuration's graph plus what the bench needs: the reference (loaded from
// `reference`), an accumulation, the error of this frame and of the mean, and display images.
GraphDesc benchGraph(const Config& config, PassRegistry& registry,
                     const std::filesystem::path& reference) {
  GraphDesc desc = GraphDesc::load(std::filesystem::path(graphsDir()) / config.graph);
  applyParams(desc, config.params, registry);
  desc.addPass("benchAccumulate", "Accumulate");
  desc.addEdge(config.output, "benchAccumulate.input");
  addErrorMeasurement(desc, {.test = config.output,
                             .referenceFile = reference.string(),
                             .errorPass = "benchFrameError",
                             .errorMap = true,
                             .displayPass = "benchFrameDisplay"});
  addErrorMeasurement(desc, {.test = "benchAccumulate.output", .errorPass = "benchMeanError"});
  desc.addPass("benchReferenceDisplay", "ToneMap");
  desc.addEdge("benchReference.color", "benchReferenceDisplay.input");
  desc.markOutput("benchReferenceDisplay.output");
  desc.markOutput(config.output);  // read back to count lit pixels
  return desc;
}

// The w x h window where `better`'s display frame is closest to the reference compared with
// `worse`'s: the largest sum of |worse - reference| - |better - reference| (rgba panels).
std::vector<uint32_t> mostImprovedWindow(const std::vector<float>& reference,
                                         const std::vector<float>& worse,
                                         const std::vector<float>& better, uint32_t width,
                                         uint32_t height, uint32_t w, uint32_t h) {
  // Summed-area table of the per-pixel gain.
  std::vector<double> table(size_t(width + 1) * (height + 1), 0.0);
  for (uint32_t y = 0; y < height; ++y) {
    for (uint32_t x = 0; x < width; ++x) {
      double gain = 0;
      for (int c = 0; c < 3; ++c) {
        size_t i = (size_t(y) * width + x) * 4 + size_t(c);
        gain += std::abs(worse[i] - reference[i]) - std::abs(better[i] - reference[i]);
      }
      table[size_t(y + 1) * (width + 1) + x + 1] = gain + table[size_t(y) * (width + 1) + x + 1] +
                                                   table[size_t(y + 1) * (width + 1) + x] -
                                                   table[size_t(y) * (width + 1) + x];
    }
  }
  double best = -1e300;
  std::vector<uint32_t> window{0, 0, w, h};
  for (uint32_t y = 0; y + h <= height; ++y) {
    for (uint32_t x = 0; x + w <= width; ++x) {
      auto at = [&](uint32_t px, uint32_t py) { return table[size_t(py) * (width + 1) + px]; };
      double sum = at(x + w, y + h) - at(x, y + h) - at(x + w, y) + at(x, y);
      if (sum > best) {
        best = sum;
        window[0] = x;
        window[1] = y;
      }
    }
  }
  return window;
}

struct Row {
  std::string kind, scene, config, camera;
  uint32_t frame = 0, spp = 0;
  double timeMs = 0, frameMs = 0;
  ErrorMetrics e;
};

// Places images side by side (all the same size, rgba floats in [0, 1]).
Image sideBySide(const std::vector<std::vector<float>>& images, uint32_t w, uint32_t h) {
  Image out{uint32_t(w * images.size()), h, 4, {}};
  out.pixels.assign(size_t(out.width) * h * 4, 0.0f);
  for (size_t i = 0; i < images.size(); ++i) {
    for (uint32_t y = 0; y < h; ++y) {
      for (uint32_t x = 0; x < w; ++x) {
        for (int c = 0; c < 4; ++c) {
          out.pixels[(size_t(y) * out.width + i * w + x) * 4 + size_t(c)] =
              images[i][(size_t(y) * w + x) * 4 + size_t(c)];
        }
      }
    }
  }
  return out;
}

// Each metric's mean over `runs` (the same frame of repeated runs).
ErrorMetrics meanMetrics(const std::vector<ErrorMetrics>& runs) {
  ErrorMetrics e{};
  for (const ErrorMetrics& r : runs) {
    e.flip += r.flip / double(runs.size());
    e.hdrFlip += r.hdrFlip / double(runs.size());
    e.relMse += r.relMse / double(runs.size());
    e.mse += r.mse / double(runs.size());
  }
  return e;
}

// The typical frame: the median of each metric over frames.
ErrorMetrics medianMetrics(const std::vector<ErrorMetrics>& frames) {
  auto medianOf = [&](double ErrorMetrics::*m) {
    std::vector<double> v;
    for (const auto& e : frames) v.push_back(e.*m);
    return median(v);
  };
  ErrorMetrics e;
  e.flip = medianOf(&ErrorMetrics::flip);
  e.hdrFlip = medianOf(&ErrorMetrics::hdrFlip);
  e.relMse = medianOf(&ErrorMetrics::relMse);
  e.mse = medianOf(&ErrorMetrics::mse);
  return e;
}

std::filesystem::path sceneFileOf(const std::string& name) {
  return std::filesystem::path(graphsDir()) / ".." / "samples" / "scenes" / (name + ".scene.json");
}

// Frames after a light change until the error is back: the first frame from which the mean
// relMSE of four frames is within 10% of the settled level (0 frames: never left it).
std::string framesToRecover(const std::vector<ErrorMetrics>& after, double settled) {
  for (size_t f = 0; f + 4 <= after.size(); ++f) {
    double mean = 0;
    for (size_t k = f; k < f + 4; ++k) mean += after[k].relMse / 4.0;
    if (mean <= 1.1 * settled) return std::to_string(f);
  }
  return "> " + std::to_string(after.size() - 3);
}

// The error a change costs until the end of the measured frames, in frames' worth of the
// settled error: sum of (relMSE / settled - 1) over the frames after it. Steadier than
// framesToRecover, whose 10% band a heavy-tailed curve crosses by chance.
double excessError(const std::vector<ErrorMetrics>& after, double settled) {
  double excess = 0;
  for (const ErrorMetrics& e : after) excess += e.relMse / settled - 1.0;
  return excess;
}

// What the light-change bench needs of both scenes: the one trained under, the one changed to
// (the same glTF, another sun) and the latter's reference.
struct LightChangeScenes {
  std::shared_ptr<const Scene> before;
  Scene after;
  std::filesystem::path reference;
};

LightChangeScenes loadLightChangeScenes(const Spec& spec, Device& device, PassRegistry& registry,
                                        ShaderLibrary& shaders, ReferenceCache& references) {
  const LightChange& lc = *spec.lightChange;
  LightChangeScenes scenes{std::make_shared<const Scene>(loadScene(sceneFileOf(lc.scene))),
                           loadScene(sceneFileOf(lc.to)),
                           {}};
  if (!scenes.before->sun || !scenes.after.sun)
    throw Error("lightChange: both '" + lc.scene + "' and '" + lc.to + "' need a sun (it moves)");
  if (scenes.before->triangleCount() != scenes.after.triangleCount())
    throw Error("lightChange: '" + lc.to + "' must be '" + lc.scene +
                "' with another sun (same glTF), but its triangle count differs");
  ReferenceRequest request;
  request.scene = sceneFileOf(lc.to);
  request.width = spec.width;
  request.height = spec.height;
  auto spp = spec.referenceSppByScene.find(lc.scene);
  request.spp = spp == spec.referenceSppByScene.end() ? spec.referenceSpp : spp->second;
  request.params = spec.referenceParams;
  scenes.reference = references.ensure(device, registry, shaders, request);
  return scenes;
}

// One configuration's light change, each figure the mean over the runs, frame by frame.
struct LightChangeErrors {
  ErrorMetrics settled;             // trained under the new light from the start
  std::vector<ErrorMetrics> after;  // [f]: f + 1 frames after the change
  std::vector<ErrorMetrics> fresh;  // [f]: the fresh start's training frame f
};

LightChangeErrors measureLightChange(const Spec& spec, const Config& config,
                                     const LightChangeScenes& scenes, GpuScene& gpu, Device& device,
                                     PassRegistry& registry, ShaderLibrary& shaders) {
  const LightChange& lc = *spec.lightChange;
  auto frameError = [&](Graph& graph) {
    return parseErrorMetrics(readBufferBytes(device, graph.buffer("benchFrameError.metrics")));
  };
  auto trainedGraph = [&](uint32_t seed) {
    GraphOptions options;
    options.width = spec.width;
    options.height = spec.height;
    options.scene = &gpu;
    options.seed = seed;
    auto graph = std::make_unique<Graph>(device, registry, shaders,
                                         benchGraph(config, registry, scenes.reference), options);
    for (uint32_t f = 0; f < spec.warmup; ++f) graph->execute();
    graph->reset();
    return graph;
  };
  std::vector<ErrorMetrics> settledRuns;
  // [frame][run]: after the change, and a fresh start's training under the new light.
  std::vector<std::vector<ErrorMetrics>> afterRuns(lc.frames), freshRuns(spec.trainFrames);
  for (uint32_t run = 0; run < lc.runs; ++run) {
    gpu.setSun(*scenes.after.sun);
    {
      auto fresh = trainedGraph(run);
      for (uint32_t f = 0; f < spec.trainFrames; ++f) {
        fresh->execute();
        freshRuns[f].push_back(frameError(*fresh));
      }
      std::vector<ErrorMetrics> frames;
      for (uint32_t f = 0; f < lc.settledFrames; ++f) {
        fresh->execute();
        frames.push_back(frameError(*fresh));
      }
      settledRuns.push_back(medianMetrics(frames));
    }
    gpu.setSun(*scenes.before->sun);
    auto changed = trainedGraph(run);
    for (uint32_t f = 0; f < spec.trainFrames; ++f) changed->execute();
    gpu.setSun(*scenes.after.sun);
    for (uint32_t f = 0; f < lc.frames; ++f) {
      changed->execute();
      afterRuns[f].push_back(frameError(*changed));
    }
    gpu.setSun(*scenes.before->sun);
  }
  auto meanOverRuns = [](const std::vector<std::vector<ErrorMetrics>>& byFrame) {
    std::vector<ErrorMetrics> mean;
    for (const std::vector<ErrorMetrics>& runs : byFrame) mean.push_back(meanMetrics(runs));
    return mean;
  };
  return {meanMetrics(settledRuns), meanOverRuns(afterRuns), meanOverRuns(freshRuns)};
}

void benchLightChange(const Spec& spec, Device& device, PassRegistry& registry,
                      ShaderLibrary& shaders, ReferenceCache& references, std::vector<Row>& rows,
                      std::ostringstream& md) {
  const LightChange& lc = *spec.lightChange;
  LightChangeScenes scenes = loadLightChangeScenes(spec, device, registry, shaders, references);
  GpuScene gpu(device, scenes.before);
  md << "\n## Light change: " << lc.scene << " to " << lc.to << "\n\nEach configuration trains "
     << spec.trainFrames << " frames under " << lc.scene << "'s sun; then the sun moves to "
     << lc.to << "'s, the geometry and camera stay, and each of the next " << lc.frames
     << " frames is scored against " << lc.to << "'s reference. *Settled* is the median of "
     << lc.settledFrames << " frames of a run trained under the new sun from the start; "
     << "*recovered after* is the first frame from which four frames' mean relMSE is within "
        "10% of it; *a fresh start settles after* applies the same rule to that run's training "
        "frames from an empty history: the floor for any recovery that restarts; *excess error* "
        "is what the change cost over all "
     << lc.frames
     << " frames, in frames' worth of the settled relMSE (the sum of relMSE / settled - 1), "
        "the steadier figure. Every figure is the mean of "
     << lc.runs
     << " run(s) with different seeds, frame by frame (one 1-spp frame's relMSE is "
        "heavy-tailed: a single run's curve crosses the 10% band by chance).\n\n| config | "
        "settled relMSE | relMSE after 1 | 2 | 4 | 8 | 16 | recovered after (frames) | a fresh "
        "start settles after | excess error (frames) | settled FLIP | FLIP after 1 |\n"
        "|---|---|---|---|---|---|---|---|---|---|---|---|\n";
  for (const Config& config : spec.configs) {
    LightChangeErrors e = measureLightChange(spec, config, scenes, gpu, device, registry, shaders);
    for (uint32_t f = 0; f < lc.frames; ++f)
      rows.push_back({"light-change", lc.to, config.name, "static", f, 1, 0, 0, e.after[f]});
    auto at = [&](uint32_t n) { return n <= e.after.size() ? e.after[n - 1].relMse : NAN; };
    char line[512];
    std::snprintf(
        line, sizeof line,
        "| %s | %.4g | %.4g | %.4g | %.4g | %.4g | %.4g | %s | %s | %.1f | %.4f | %.4f |\n",
        config.name.c_str(), e.settled.relMse, at(1), at(2), at(4), at(8), at(16),
        framesToRecover(e.after, e.settled.relMse).c_str(),
        framesToRecover(e.fresh, e.settled.relMse).c_str(), excessError(e.after, e.settled.relMse),
        e.settled.flip, e.after[0].flip);
    md << line;
    std::fprintf(stderr, "bench-quality: light change / %s: settled relMSE %.4g, after 1 %.4g\n",
                 config.name.c_str(), e.settled.relMse, at(1));
  }
}

// One configuration's results on one scene.
struct Summary {
  std::string config;
  double frameMs;
  std::map<std::string, double> passMs;
  ErrorMetrics oneSpp;
  double litPixels = 0;  // median share of the reference's non-black pixels a 1-spp frame lights
  std::vector<ErrorMetrics> meanAfter;  // [k-1]: mean of k frames
  ErrorMetrics moving;                  // medians over the moving camera's frames
};

// One seed's static-camera run of every configuration of a scene.
struct StaticRun {
  std::vector<Summary> summaries;            // [config]
  std::vector<std::vector<double>> frameMs;  // [config][scored frame], timed side by side
  std::vector<double> meanRelMse;            // [config]: the mean over the scored frames
};

// The images of a scene's strip, left to right, and their captions.
struct Panels {
  std::vector<std::vector<float>> images;
  std::vector<std::string> names{"reference"};
};

// What stays the same while a scene's configurations run.
struct SceneRun {
  const Spec& spec;
  const std::string& sceneName;
  const Scene& scene;
  GpuScene& gpu;
  Device& device;
  PassRegistry& registry;
  ShaderLibrary& shaders;

  GraphOptions graphOptions() const {
    GraphOptions options;
    options.width = spec.width;
    options.height = spec.height;
    options.scene = &gpu;
    return options;
  }
};

// The scene's references: the static camera's, and one per scored frame of a moving camera
// (none without a camera path), rendered now where the cache has none.
struct SceneReferences {
  std::filesystem::path still;
  std::vector<std::filesystem::path> moving;
};

SceneReferences ensureSceneReferences(const SceneRun& run, const std::filesystem::path& sceneFile,
                                      ReferenceCache& references) {
  const Spec& spec = run.spec;
  ReferenceRequest request;
  request.scene = sceneFile;
  request.width = spec.width;
  request.height = spec.height;
  auto sppOverride = spec.referenceSppByScene.find(run.sceneName);
  request.spp =
      sppOverride == spec.referenceSppByScene.end() ? spec.referenceSpp : sppOverride->second;
  request.params = spec.referenceParams;
  SceneReferences refs;
  refs.still = references.ensure(run.device, run.registry, run.shaders, request);
  if (!run.scene.cameraPath.empty()) {
    for (uint32_t f = 0; f < spec.movingFrames; ++f) {
      ReferenceRequest r = request;
      r.cameraTime = float(f) / spec.fps;
      refs.moving.push_back(references.ensure(run.device, run.registry, run.shaders, r));
    }
  }
  return refs;
}

// The share of `reference`'s non-black pixels that are non-black in `frame` (rgba images): at
// 1 spp, where most paths find no light, the pixels the estimator reached at all.
double litPixelShare(const std::vector<float>& reference, const std::vector<float>& frame) {
  size_t lit = 0, shown = 0;
  for (size_t i = 0; i + 3 < std::min(reference.size(), frame.size()); i += 4) {
    if (!(reference[i] > 0.0f || reference[i + 1] > 0.0f || reference[i + 2] > 0.0f)) continue;
    ++shown;
    lit += frame[i] > 0.0f || frame[i + 1] > 0.0f || frame[i + 2] > 0.0f;
  }
  return shown > 0 ? double(lit) / double(shown) : 0.0;
}

// One seed's static camera for every configuration: warm-up, training, then `frames` scored
// frames, the configurations' frames executed side by side so each frame's time is taken
// under the same load as its twins' (this machine's timings drift 1.5x between runs). With
// `rows` and `panels`, adds the frame and accumulated rows and each configuration's panels.
StaticRun runStaticCameras(const SceneRun& run, const std::filesystem::path& reference,
                           uint32_t seed, std::vector<Row>* rows, Panels* panels) {
  const Spec& spec = run.spec;
  Device& device = run.device;
  const std::string& sceneName = run.sceneName;
  GraphOptions options = run.graphOptions();
  options.seed = seed;
  std::vector<std::unique_ptr<Graph>> graphs;
  for (const Config& config : spec.configs) {
    graphs.push_back(std::make_unique<Graph>(device, run.registry, run.shaders,
                                             benchGraph(config, run.registry, reference), options));
    // The mean starts at the first scored frame: warm-up and training frames are not samples
    // of the trained configuration, and they would give every configuration trainFrames
    // samples for free, which equal time would not count.
    graphs.back()->setParam("benchAccumulate", "enabled", false);
    // Nobody scores the warm-up and training frames: the error passes (FLIP and HDR-FLIP at
    // every exposure) would be most of the bench's time.
    graphs.back()->setParam("benchFrameError", "enabled", false);
    graphs.back()->setParam("benchMeanError", "enabled", false);
  }
  auto executeAll = [&](uint32_t frames) {
    for (uint32_t f = 0; f < frames; ++f)
      for (auto& g : graphs) g->execute();
  };
  executeAll(spec.warmup);
  for (auto& g : graphs) g->reset();
  executeAll(spec.trainFrames);
  for (auto& g : graphs) {
    g->setParam("benchAccumulate", "enabled", true);
    g->setParam("benchFrameError", "enabled", true);
    g->setParam("benchMeanError", "enabled", rows != nullptr);  // the tables' seed only
  }
  const std::vector<float> referenceDisplay =
      readTexture(device, graphs[0]->texture("benchReferenceDisplay.output"));
  size_t n = spec.configs.size();
  StaticRun result;
  result.frameMs.assign(n, {});
  result.meanRelMse.assign(n, 0.0);
  std::vector<std::map<std::string, std::vector<double>>> passMs(n);
  std::vector<std::vector<ErrorMetrics>> frameErrors(n);
  std::vector<std::vector<double>> litShares(n);
  for (size_t c = 0; c < n; ++c) result.summaries.push_back({.config = spec.configs[c].name});
  for (uint32_t f = 0; f < spec.frames; ++f) {
    for (size_t c = 0; c < n; ++c) {
      Graph& graph = *graphs[c];
      const Config& config = spec.configs[c];
      graph.execute();
      double ms = 0;
      for (const PassTiming& t : graph.lastTimings()) {
        if (isBenchPass(t.pass)) continue;
        ms += t.ms;
        passMs[c][t.pass].push_back(t.ms);
      }
      result.frameMs[c].push_back(ms);
      frameErrors[c].push_back(
          parseErrorMetrics(readBufferBytes(device, graph.buffer("benchFrameError.metrics"))));
      result.meanRelMse[c] += frameErrors[c].back().relMse / double(spec.frames);
      if (!rows) continue;
      litShares[c].push_back(
          litPixelShare(referenceDisplay, readTexture(device, graph.texture(config.output))));
      result.summaries[c].meanAfter.push_back(
          parseErrorMetrics(readBufferBytes(device, graph.buffer("benchMeanError.metrics"))));
      rows->push_back(
          {"frame", sceneName, config.name, "static", f, 1, 0, ms, frameErrors[c].back()});
    }
  }
  for (size_t c = 0; c < n; ++c) {
    Summary& summary = result.summaries[c];
    summary.frameMs = median(result.frameMs[c]);
    for (auto& [p, v] : passMs[c]) summary.passMs[p] = median(v);
    summary.oneSpp = medianMetrics(frameErrors[c]);
    if (!rows) continue;
    summary.litPixels = median(litShares[c]);
    for (uint32_t k = 1; k <= spec.frames; ++k) {
      rows->push_back({"accumulated", sceneName, summary.config, "static", k - 1, k,
                       k * summary.frameMs, summary.frameMs, summary.meanAfter[k - 1]});
    }
  }
  if (panels) {
    panels->images.push_back(referenceDisplay);
    for (size_t c = 0; c < n; ++c) {
      panels->images.push_back(readTexture(device, graphs[c]->texture("benchFrameDisplay.output")));
      panels->images.push_back(readTexture(device, graphs[c]->texture("benchFrameError.errorMap")));
      panels->names.push_back(spec.configs[c].name + " (1 spp)");
      panels->names.push_back(spec.configs[c].name + " FLIP");
    }
  }
  return result;
}

// The moving camera: trained at time 0, then one scored frame per reference; the medians.
ErrorMetrics runMovingCamera(const SceneRun& run, const Config& config,
                             const std::vector<std::filesystem::path>& references,
                             std::vector<Row>& rows) {
  const Spec& spec = run.spec;
  Graph moving(run.device, run.registry, run.shaders,
               benchGraph(config, run.registry, references[0]), run.graphOptions());
  moving.setCamera(run.scene.cameraAt(0.0f));
  for (uint32_t f = 0; f < spec.trainFrames; ++f) moving.execute();
  std::vector<ErrorMetrics> movingErrors;
  for (uint32_t f = 0; f < spec.movingFrames; ++f) {
    moving.setParam("benchReference", "file", references[f].string());
    moving.setCamera(run.scene.cameraAt(float(f) / spec.fps));
    moving.execute();
    double ms = 0;
    for (const PassTiming& t : moving.lastTimings()) ms += isBenchPass(t.pass) ? 0.0 : t.ms;
    movingErrors.push_back(
        parseErrorMetrics(readBufferBytes(run.device, moving.buffer("benchFrameError.metrics"))));
    rows.push_back(
        {"frame", run.sceneName, config.name, "moving", f, 1, 0, ms, movingErrors.back()});
  }
  return medianMetrics(movingErrors);
}

// The scene's table: time, 1-spp errors, ratios to the first configuration, equal time.
void writeSceneTable(std::ostream& md, const SceneRun& run, const std::vector<Summary>& summaries,
                     bool moving) {
  const Spec& spec = run.spec;
  const std::string& sceneName = run.sceneName;
  // Equal time: the budget is the longest time every configuration can fill with its scored
  // frames (`frames` frames of the fastest); each gets the frames it can afford in it. A budget
  // of one frame of the slowest would leave one or two frames to each, and rounding decide.
  double budget = std::numeric_limits<double>::infinity();
  for (const Summary& s : summaries) budget = std::min(budget, s.frameMs * spec.frames);
  // Ratios against the first configuration (>1: this one has less error).
  const Summary& first = summaries.front();
  md << "\n## " << sceneName << "\n\n| config | frame ms | passes (ms) | FLIP 1 spp | "
     << "HDR-FLIP 1 spp | relMSE 1 spp | FLIP " << first.config << "/this | relMSE " << first.config
     << "/this | lit pixels 1 spp | spp at equal time | FLIP equal time | relMSE equal time |"
     << (moving ? " FLIP moving | relMSE moving | FLIP moving " + first.config + "/this |" : "")
     << "\n|---|---|---|---|---|---|---|---|---|---|---|---|" << (moving ? "---|---|---|" : "")
     << "\n";
  char line[512];
  for (const Summary& s : summaries) {
    uint32_t k =
        std::clamp(uint32_t(std::floor(budget / std::max(s.frameMs, 1e-9) * (1.0 + 1e-9))), 1u,
                   spec.frames);  // (1 + 1e-9): the fastest's own frames, not one fewer
    std::string passes;
    for (const auto& [p, ms] : s.passMs) {
      char item[96];
      std::snprintf(item, sizeof item, "%s%s %.2f", passes.empty() ? "" : ", ", p.c_str(), ms);
      passes += item;
    }
    const ErrorMetrics& eq = s.meanAfter[k - 1];
    std::snprintf(line, sizeof line,
                  "| %s | %.2f | %s | %.4f | %.4f | %.4g | %.2f | %.2f | %.3f | %u | %.4f | %.4g |",
                  s.config.c_str(), s.frameMs, passes.c_str(), s.oneSpp.flip, s.oneSpp.hdrFlip,
                  s.oneSpp.relMse, first.oneSpp.flip / s.oneSpp.flip,
                  first.oneSpp.relMse / s.oneSpp.relMse, s.litPixels, k, eq.flip, eq.relMse);
    md << line;
    if (moving) {
      std::snprintf(line, sizeof line, " %.4f | %.4g | %.2f |", s.moving.flip, s.moving.relMse,
                    first.moving.flip / s.moving.flip);
      md << line;
    }
    md << "\n";
  }
}

std::vector<Efficiency> efficiencies(const Spec& spec, const std::string& scene,
                                     const std::vector<StaticRun>& runs) {
  std::vector<Efficiency> result;
  for (size_t c = 0; c < spec.configs.size(); ++c) {
    const Config& config = spec.configs[c];
    size_t b = size_t(findConfig(spec, config.baseline) - spec.configs.data());
    std::vector<double> efficiency, gain, time;
    for (const StaticRun& r : runs) {
      time.push_back(medianRatio(r.frameMs[c], r.frameMs[b]));
      gain.push_back(r.meanRelMse[b] / r.meanRelMse[c]);
      efficiency.push_back(efficiencyOver(r.meanRelMse[b], r.meanRelMse[c], time.back()));
    }
    result.push_back({scene, config.name, config.baseline, meanInterval95(efficiency),
                      meanInterval95(gain), meanInterval95(time)});
  }
  return result;
}

// What compare_grid.py labels the scene's strip with (the strip's panel order: the
// reference, then each configuration's 1-spp frame and FLIP map).
void writePanelsJson(const std::filesystem::path& file, const Spec& spec, const Device& device,
                     const std::string& scene, const std::vector<Summary>& summaries,
                     const std::vector<Efficiency>& efficiency) {
  Json j = {{"width", spec.width},
            {"height", spec.height},
            {"scene", scene},
            {"device", device.name()},
            {"configs", Json::array()}};
  for (size_t c = 0; c < summaries.size(); ++c) {
    const Efficiency& e = efficiency[c];
    auto finite = [](double v) { return std::isfinite(v) ? v : 0.0; };
    j["configs"].push_back({{"name", summaries[c].config},
                            {"frameMs", summaries[c].frameMs},
                            {"relMse", summaries[c].oneSpp.relMse},
                            {"flip", summaries[c].oneSpp.flip},
                            {"baseline", e.baseline},
                            {"efficiency", finite(e.efficiency.mean)},
                            {"efficiencyLow", finite(e.efficiency.low)},
                            {"efficiencyHigh", finite(e.efficiency.high)},
                            {"verdict", equalTimeVerdict(e.efficiency)}});
  }
  writeFileAtomically(file, j.dump(1));
}

// Frame times of `costConfigs` at the larger `costSizes` (nothing when the spec has none).
void writeCostTable(std::ostream& md, const SceneRun& run) {
  const Spec& spec = run.spec;
  char line[512];
  if (!spec.costSizes.empty() && !spec.costConfigs.empty()) {
    md << "\nCost at larger sizes: median GPU ms over " << spec.costFrames
       << " frames after up to 16 training frames.\n"
       << "\n| config | size | frame ms | frame / first config | passes (ms) "
          "|\n|---|---|---|---|---|\n";
    for (const std::string& size : spec.costSizes) {
      auto [w, h] = parseSize(size);  // checked when the spec was read
      double baseline = 0;
      for (const std::string& name : spec.costConfigs) {
        const Config& config = *std::find_if(spec.configs.begin(), spec.configs.end(),
                                             [&](const Config& c) { return c.name == name; });
        GraphDesc desc = GraphDesc::load(std::filesystem::path(graphsDir()) / config.graph);
        applyParams(desc, config.params, run.registry);
        // Timed after up to 16 training frames (k has reached kMax by then), since how
        // often a lobe is sampled changes the trace's cost.
        FrameTiming t =
            measureGraph(run.device, run.registry, run.shaders, run.gpu, desc, w, h,
                         int(spec.warmup + std::min(spec.trainFrames, 16u)), int(spec.costFrames));
        if (baseline == 0) baseline = t.frameMs;
        std::string passes;
        for (const auto& [p, ms] : t.passMs) {
          char item[96];
          std::snprintf(item, sizeof item, "%s%s %.2f", passes.empty() ? "" : ", ", p.c_str(), ms);
          passes += item;
        }
        std::snprintf(line, sizeof line, "| %s | %s | %.2f | %.3f | %s |\n", name.c_str(),
                      size.c_str(), t.frameMs, t.frameMs / baseline, passes.c_str());
        md << line;
      }
    }
  }
}

// The scene's strip of panels, and a zoomed crop where the Python environment exists.
void writePanels(std::ostream& md, const Spec& spec, const std::string& sceneName,
                 const Panels& shownPanels, const std::filesystem::path& out) {
  const std::vector<std::vector<float>>& panels = shownPanels.images;
  const std::vector<std::string>& panelNames = shownPanels.names;
  Image strip = sideBySide(panels, spec.width, spec.height);
  std::string stripName = spec.name + "-" + sceneName + ".png";
  saveImage(out / stripName, strip);
  md << "\n![" << sceneName << "](" << stripName << ")\n\nLeft to right: ";
  for (size_t i = 0; i < panelNames.size(); ++i) md << (i ? ", " : "") << panelNames[i];
  md << ".\n";
  std::vector<uint32_t> crop = spec.crop;
  bool autoCrop = spec.autoCropWidth > 0 && panels.size() >= 4;
  if (autoCrop) {
    crop = mostImprovedWindow(panels[0], panels[1], panels[3], spec.width, spec.height,
                              spec.autoCropWidth, spec.autoCropHeight);
  }
  if (!crop.empty()) {
    std::string cropName = spec.name + "-" + sceneName + "-crop.png";
    std::vector<std::string> command{venvPython(), scriptPath("crop_panels.py"),
                                     (out / stripName).string(), std::to_string(spec.width),
                                     std::to_string(spec.height)};
    for (uint32_t v : crop) command.push_back(std::to_string(v));
    command.push_back(std::to_string(spec.cropScale));
    command.push_back((out / cropName).string());
    size_t shown = std::min<size_t>(panelNames.size(), 5);
    for (size_t i = 0; i < shown; ++i) command.push_back(std::to_string(i));
    std::string line;
    for (const std::string& c : command) line += (line.empty() ? "" : " ") + c;
    if (std::filesystem::exists(venvPython()) && std::system(line.c_str()) == 0) {
      md << "\n![" << sceneName << " crop](" << cropName << ")\n\nZoomed (" << spec.cropScale
         << "x, pixels " << crop[0] << "," << crop[1] << " size " << crop[2] << "x" << crop[3]
         << (autoCrop ? ", placed where " + spec.configs[1].name + " removes the most error of " +
                            spec.configs[0].name
                      : std::string())
         << "): ";
      for (size_t i = 0; i < shown; ++i) md << (i ? ", " : "") << panelNames[i];
      md << ".\n";
    }
  }
}

// Every measurement as CSV, and the plots drawn from it when the Python environment exists.
void writeCsvAndPlots(std::ostream& md, const Spec& spec, const std::vector<Row>& rows,
                      const std::filesystem::path& out) {
  std::ostringstream csv;
  csv << "kind,scene,config,camera,frame,spp,time_ms,frame_ms,flip,hdrflip,relmse,mse\n";
  for (const Row& r : rows) {
    csv << r.kind << "," << r.scene << "," << r.config << "," << r.camera << "," << r.frame << ","
        << r.spp << "," << r.timeMs << "," << r.frameMs << "," << r.e.flip << "," << r.e.hdrFlip
        << "," << r.e.relMse << "," << r.e.mse << "\n";
  }
  writeFileAtomically(out / (spec.name + ".csv"), csv.str());
  std::filesystem::path python = venvPython();
  std::filesystem::path script = scriptPath("plot_bench.py");
  std::string prefix = (out / spec.name).string();
  std::string command = python.string() + " " + script.string() + " " + prefix + ".csv " + prefix;
  if (std::filesystem::exists(python) && std::system(command.c_str()) == 0) {
    md << "\n## Plots\n";
    if (!spec.scenes.empty()) {
      md << "\n![error against time](" << spec.name << "-error-vs-time.png)\n\n"
         << "![error over frames](" << spec.name << "-error-over-frames.png)\n";
    }
    if (spec.lightChange)
      md << "\n![after the light moved](" << spec.name << "-light-change.png)\n";
  } else {
    md << "\n(Plots need the project's Python environment: bash scripts/setup-python.sh.)\n";
  }
}

}  // namespace

void checkQualitySpec(const std::filesystem::path& specFile, PassRegistry& registry) {
  Spec spec = loadSpec(specFile);
  std::string f = specFile.string();
  std::vector<std::pair<std::string, std::string>> scenes;  // (field, name)
  for (size_t i = 0; i < spec.scenes.size(); ++i)
    scenes.emplace_back("scenes[" + std::to_string(i) + "]", spec.scenes[i]);
  if (spec.lightChange) {
    scenes.emplace_back("lightChange.scene", spec.lightChange->scene);
    scenes.emplace_back("lightChange.to", spec.lightChange->to);
  }
  for (const auto& [field, name] : scenes) {
    if (!std::filesystem::exists(sceneFileOf(name)))
      throw Error(f + ": " + field + ": no scene '" + name + "' (looked for " +
                  sceneFileOf(name).lexically_normal().string() + ")");
  }
  for (size_t i = 0; i < spec.configs.size(); ++i) {
    const Config& config = spec.configs[i];
    try {
      checkPassParams(benchGraph(config, registry, "reference.exr"), registry);
    } catch (const Error& e) {
      throw Error(f + ": configs[" + std::to_string(i) + "] (" + config.name + "): " + e.what());
    }
  }
}

int benchQuality(const CommonOptions& common, const std::string& specFile,
                 const std::string& outDir) {
  Spec spec = loadSpec(specFile);
  Device device(deviceOptions(common));
  // The linked passes, registered first so the bench runs the code it was built with.
  PassRegistry registry;
  registerAllPasses(registry);
  loadPlugins(registry, common);
  auto shaders = ShaderLibrary::createDefault();
  ReferenceCache references(ReferenceCache::defaultFolder(),
                            std::filesystem::path(graphsDir()) / "reference.json", passesDir());
  std::filesystem::path out(outDir);
  std::filesystem::create_directories(out);
  std::vector<Row> rows;
  std::vector<Efficiency> allEfficiency;
  std::ostringstream head, md;
  head << "# " << spec.name << "\n\n"
       << spec.description << "\n\nDevice: " << device.name() << ". Size " << spec.width << "x"
       << spec.height << "; references: " << spec.referenceSpp << " spp";
  for (const auto& [scene, spp] : spec.referenceSppByScene)
    head << " (" << scene << ": " << spp << ")";
  head << " of graphs/reference.json (cached by input hash). Times are medians of GPU "
          "timestamps over "
       << spec.frames << " frames after " << spec.warmup << " warm-up frames and "
       << spec.trainFrames
       << " training frames, for the configuration's own passes. Errors: FLIP (LDR, 67 ppd), "
          "HDR-FLIP, relMSE (eps 0.01), against the reference.\n\nRegenerate with:\n\n```\n"
       << "build/bin/guidegraph bench-quality " << specFile << " --out " << outDir << "\n```\n";

  for (const std::string& sceneName : spec.scenes) {
    std::filesystem::path sceneFile = sceneFileOf(sceneName);
    auto scene = std::make_shared<const Scene>(loadScene(sceneFile));
    GpuScene gpu(device, scene);
    SceneRun run{spec, sceneName, *scene, gpu, device, registry, *shaders};
    SceneReferences refs = ensureSceneReferences(run, sceneFile, references);
    Panels panels;
    std::vector<StaticRun> seedRuns;
    for (uint32_t seed = 0; seed < spec.seeds; ++seed) {
      seedRuns.push_back(runStaticCameras(run, refs.still, seed, seed == 0 ? &rows : nullptr,
                                          seed == 0 ? &panels : nullptr));
    }
    std::vector<Summary>& summaries = seedRuns.front().summaries;
    for (size_t c = 0; c < spec.configs.size(); ++c) {
      Summary& summary = summaries[c];
      if (!refs.moving.empty())
        summary.moving = runMovingCamera(run, spec.configs[c], refs.moving, rows);
      std::fprintf(stderr, "bench-quality: %s / %s: %.1f ms, FLIP %.4f\n", sceneName.c_str(),
                   summary.config.c_str(), summary.frameMs, summary.oneSpp.flip);
    }
    std::vector<Efficiency> sceneEfficiency = efficiencies(spec, sceneName, seedRuns);
    allEfficiency.insert(allEfficiency.end(), sceneEfficiency.begin(), sceneEfficiency.end());
    writeSceneTable(md, run, summaries, !refs.moving.empty());
    writeEfficiencyTable(md, spec.frames, spec.seeds, sceneEfficiency);
    writePanelsJson(out / (spec.name + "-" + sceneName + "-panels.json"), spec, device, sceneName,
                    summaries, sceneEfficiency);
    writeCostTable(md, run);
    writePanels(md, spec, sceneName, panels, out);
  }

  if (spec.lightChange) benchLightChange(spec, device, registry, *shaders, references, rows, md);

  writeCsvAndPlots(md, spec, rows, out);
  if (!allEfficiency.empty()) {
    writeEqualTimeSummary(head, device.name(), allEfficiency);
    writeEfficiencyCsv(out / (spec.name + "-efficiency.csv"), allEfficiency);
  }
  std::string report = head.str() + md.str();
  writeFileAtomically(out / (spec.name + ".md"), report);
  std::fputs(report.c_str(), stdout);
  return reportValidation(device);
}

}  // namespace guidegraph::cli
