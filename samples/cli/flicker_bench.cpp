// `guidegraph bench-flicker`: how steady and how accurate denoised graphs are on a static
// camera without jitter. For each scene and graph, every frame is compared with the previous
// frame (flicker) and with a cached converged reference (relMSE and FLIP via ErrorMeasure),
// both for the graph's denoised output and for its unfiltered 1-spp input; the SVGF pass's
// stages are timed with its own GPU timestamps.
#include "flicker_bench.h"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <fstream>
#include <map>
#include <memory>
#include <sstream>

#include "ErrorMeasure/error_measure.h"
#include "common/all_passes.h"
#include "guidegraph/device.h"
#include "guidegraph/error.h"
#include "guidegraph/gpu_scene.h"
#include "guidegraph/graph.h"
#include "guidegraph/image_io.h"
#include "guidegraph/registry.h"
#include "guidegraph/resource.h"
#include "measurement.h"
#include "reference_cache.h"

namespace guidegraph::cli {
namespace {

std::filesystem::path graphFile(const std::string& name) {
  if (name.find('/') != std::string::npos || name.ends_with(".json")) return name;
  return std::filesystem::path(graphsDir()) / (name + ".json");
}

std::string graphLabel(const std::string& name) {
  return std::filesystem::path(name).stem().string();
}

// What the bench measures in a graph: the SVGF pass's colour (else trace.color), and the
// unfiltered 1-spp colour as the baseline when the graph has a trace pass.
struct Targets {
  std::string output, baseline, svgfPass;
};

Targets findTargets(const GraphDesc& desc) {
  Targets t;
  for (const GraphDesc::Pass& p : desc.passes) {
    if (p.type == "SVGF" && t.svgfPass.empty()) t.svgfPass = p.name;
    if (p.name == "trace") t.baseline = "trace.color";
  }
  t.output = !t.svgfPass.empty() ? t.svgfPass + ".color" : t.baseline;
  if (t.output.empty()) throw Error(desc.file + ": has neither an SVGF pass nor a trace pass");
  if (t.baseline == t.output) t.baseline.clear();
  return t;
}

// The graph plus the reference (loaded from `reference`), error measures and display images
// the bench reads; the G-buffer without jitter so a converged image is the same every frame.
GraphDesc flickerGraph(GraphDesc desc, const Targets& t, const std::filesystem::path& reference) {
  for (GraphDesc::Pass& p : desc.passes) {
    if (p.type == "GBuffer") p.params["jitter"] = false;
  }
  auto measure = [&](const std::string& source, const std::string& suffix) {
    addErrorMeasurement(desc, {.test = source,
                               .referenceFile = reference.string(),
                               .errorPass = "benchError" + suffix,
                               .displayPass = "benchDisplay" + suffix,
                               .displayParams = {{"operator", "aces"}}});
    desc.markOutput(source);
  };
  measure(t.output, "");
  if (!t.baseline.empty()) measure(t.baseline, "Baseline");
  return desc;
}

// Mean over pixels and RGB of |a - b| (rgba texels).
double meanAbsDifference(const std::vector<float>& a, const std::vector<float>& b) {
  if (a.size() != b.size() || a.empty()) return NAN;
  double sum = 0;
  size_t n = 0;
  for (size_t i = 0; i < a.size(); i += 4) {
    for (size_t c = 0; c < 3; ++c) sum += std::abs(double(a[i + c]) - double(b[i + c]));
    n += 3;
  }
  return sum / double(n);
}

struct Row {
  std::string scene, graph;
  uint32_t frame = 0;
  double temporalLdr = NAN, temporalLinear = NAN, relMse = 0, flip = 0;
  double baseTemporalLdr = NAN, baseRelMse = NAN, baseFlip = NAN;
  double svgfMs = 0, frameMs = 0;
};

std::string number(double v, const char* format = "%.4g") {
  if (!std::isfinite(v)) return "";
  char text[64];
  std::snprintf(text, sizeof text, format, v);
  return text;
}

double meanOver(const std::vector<Row>& rows, double Row::*field, uint32_t fromFrame) {
  double sum = 0;
  uint32_t n = 0;
  for (const Row& r : rows) {
    if (r.frame < fromFrame || !std::isfinite(r.*field)) continue;
    sum += r.*field;
    ++n;
  }
  return n ? sum / n : NAN;
}

}  // namespace

int benchFlicker(const CommonOptions& common, const FlickerOptions& options) {
  auto [width, height] = parseSize(options.size);
  uint32_t frames = std::max(2u, options.frames);
  std::vector<std::string> graphNames = splitList(options.graphs);
  std::vector<std::string> sceneNames = splitList(options.scenes);
  if (graphNames.empty()) throw Error("--graphs: expected a comma-separated list of graphs");
  if (sceneNames.empty()) throw Error("--scenes: expected a comma-separated list of scenes");

  Device device(deviceOptions(common));
  // The linked passes, registered first so the bench runs the code it was built with.
  PassRegistry registry;
  registerAllPasses(registry);
  loadPlugins(registry, common);
  auto shaders = ShaderLibrary::createDefault();
  ReferenceCache references(options.referenceDir.empty()
                                ? ReferenceCache::defaultFolder()
                                : std::filesystem::path(options.referenceDir),
                            std::filesystem::path(graphsDir()) / "reference.json", passesDir());
  std::filesystem::path out(options.out);
  std::filesystem::create_directories(out);
  bool timestamps = device.timestampPeriodNs() > 0;

  std::vector<Row> rows;
  std::vector<std::string> skipped;
  // (scene, graph) -> stage -> per-frame ms
  std::map<std::pair<std::string, std::string>, std::vector<std::pair<std::string, double>>>
      stageMedians;
  std::ostringstream md;
  md << "# SVGF flicker and error\n\nDevice: " << device.name() << ". Size " << width << "x"
     << height << ", " << frames
     << " frames per graph from a fresh history, static camera, no jitter. References: "
     << options.referenceSpp
     << " spp of graphs/reference.json (cached by input hash).\n\n"
        "- **temporal (LDR)**: mean over pixels and RGB of |frame - previous frame| of the "
        "ACES tone-mapped, sRGB-encoded output in [0, 1] (the flicker a viewer sees); "
        "**temporal (linear)** the same on the linear HDR output.\n"
        "- **relMSE** (epsilon 0.01) and **FLIP** (LDR, 67 ppd): ErrorMeasure against the "
        "reference.\n"
        "- Means over the second half of the frames (the converged regime); **1 spp** columns "
        "are the unfiltered trace.color of the same graph.\n";

  for (const std::string& sceneName : sceneNames) {
    std::filesystem::path sceneFile = std::filesystem::path(graphsDir()) / ".." / "samples" /
                                      "scenes" / (sceneName + ".scene.json");
    auto scene = std::make_shared<const Scene>(loadScene(sceneFile));
    GpuScene gpu(device, scene);
    ReferenceRequest request;
    request.scene = sceneFile;
    request.width = width;
    request.height = height;
    request.spp = options.referenceSpp;
    std::filesystem::path referenceFile = references.ensure(device, registry, *shaders, request);

    md << "\n## " << sceneName
       << "\n\n| graph | temporal (LDR) | temporal (linear) | relMSE | FLIP | temporal 1 spp "
          "(LDR) | relMSE 1 spp | FLIP 1 spp | SVGF ms | frame ms |\n"
          "|---|---|---|---|---|---|---|---|---|---|\n";
    for (const std::string& graphName : graphNames) {
      std::string label = graphLabel(graphName);
      GraphOptions graphOptions;
      graphOptions.width = width;
      graphOptions.height = height;
      graphOptions.scene = &gpu;
      std::unique_ptr<Graph> graph;
      Targets targets;
      try {
        GraphDesc desc = GraphDesc::load(graphFile(graphName));
        targets = findTargets(desc);
        graph = std::make_unique<Graph>(device, registry, *shaders,
                                        flickerGraph(desc, targets, referenceFile), graphOptions);
      } catch (const Error& e) {
        std::string why = label + " (" + sceneName + "): " + e.what();
        std::fprintf(stderr, "bench-flicker: skipping %s\n", why.c_str());
        skipped.push_back(why);
        continue;
      }
      std::vector<Row> graphRows;
      std::vector<float> previousLdr, previousLinear, previousBaseLdr;
      std::map<std::string, std::vector<double>> stages;
      std::vector<std::string> stageOrder;
      for (uint32_t f = 0; f < frames; ++f) {
        graph->execute();
        Row r;
        r.scene = sceneName;
        r.graph = label;
        r.frame = f;
        ErrorMetrics e =
            parseErrorMetrics(readBufferBytes(device, graph->buffer("benchError.metrics")));
        r.relMse = e.relMse;
        r.flip = e.flip;
        std::vector<float> ldr = readTexture(device, graph->texture("benchDisplay.output"));
        std::vector<float> linear = readTexture(device, graph->texture(targets.output));
        if (f > 0) {
          r.temporalLdr = meanAbsDifference(ldr, previousLdr);
          r.temporalLinear = meanAbsDifference(linear, previousLinear);
        }
        previousLdr = std::move(ldr);
        previousLinear = std::move(linear);
        if (!targets.baseline.empty()) {
          ErrorMetrics b = parseErrorMetrics(
              readBufferBytes(device, graph->buffer("benchErrorBaseline.metrics")));
          r.baseRelMse = b.relMse;
          r.baseFlip = b.flip;
          std::vector<float> baseLdr =
              readTexture(device, graph->texture("benchDisplayBaseline.output"));
          if (f > 0) r.baseTemporalLdr = meanAbsDifference(baseLdr, previousBaseLdr);
          previousBaseLdr = std::move(baseLdr);
        }
        for (const PassTiming& t : graph->lastTimings()) {
          if (isBenchPass(t.pass)) continue;
          r.frameMs += t.ms;
          if (t.pass != targets.svgfPass) continue;
          r.svgfMs = t.ms;
          for (const StageTiming& s : t.stages) {
            if (!stages.count(s.name)) stageOrder.push_back(s.name);
            stages[s.name].push_back(s.ms);
          }
        }
        graphRows.push_back(r);
      }
      auto& medians = stageMedians[{sceneName, label}];
      for (const std::string& s : stageOrder) medians.push_back({s, median(stages[s])});

      uint32_t half = frames / 2;
      std::vector<double> svgfMs, frameMs;
      for (const Row& r : graphRows) {
        svgfMs.push_back(r.svgfMs);
        frameMs.push_back(r.frameMs);
      }
      md << "| " << label << " | " << number(meanOver(graphRows, &Row::temporalLdr, half)) << " | "
         << number(meanOver(graphRows, &Row::temporalLinear, half)) << " | "
         << number(meanOver(graphRows, &Row::relMse, half)) << " | "
         << number(meanOver(graphRows, &Row::flip, half)) << " | "
         << number(meanOver(graphRows, &Row::baseTemporalLdr, half)) << " | "
         << number(meanOver(graphRows, &Row::baseRelMse, half)) << " | "
         << number(meanOver(graphRows, &Row::baseFlip, half)) << " | "
         << (timestamps ? number(median(svgfMs), "%.3f") : "n/a") << " | "
         << (timestamps ? number(median(frameMs), "%.3f") : "n/a") << " |\n";
      rows.insert(rows.end(), graphRows.begin(), graphRows.end());
      std::fprintf(stderr, "bench-flicker: %s / %s: relMSE %.4g (1 spp %.4g)\n", sceneName.c_str(),
                   label.c_str(), graphRows.back().relMse, graphRows.back().baseRelMse);
    }
  }

  md << "\n## SVGF cost per stage\n\n";
  bool anyStages = false;
  for (const auto& [key, medians] : stageMedians) anyStages |= !medians.empty();
  if (anyStages) {
    md << "Medians over the frames of GPU timestamps the SVGF pass writes between its "
          "dispatches (ms).\n\n| scene | graph | stage | ms |\n|---|---|---|---|\n";
    for (const auto& [key, medians] : stageMedians) {
      double total = 0;
      for (const auto& [stage, ms] : medians) {
        md << "| " << key.first << " | " << key.second << " | " << stage << " | "
           << number(ms, "%.3f") << " |\n";
        total += ms;
      }
      md << "| " << key.first << " | " << key.second << " | **total** | " << number(total, "%.3f")
         << " |\n";
    }
  } else if (!timestamps) {
    md << "This device has no timestamp queries, so stages are not timed on the GPU. Instead "
          "each measured graph ran with SVGF iterations 0 to 5; the table gives the median "
          "CPU wall time of a whole frame (submission and wait included), so the difference "
          "between rows is the cost of one a-trous iteration.\n\n"
          "| scene | graph | iterations | frame ms (wall) |\n|---|---|---|---|\n";
    for (const auto& [key, medians] : stageMedians) {
      (void)medians;
      std::filesystem::path sceneFile = std::filesystem::path(graphsDir()) / ".." / "samples" /
                                        "scenes" / (key.first + ".scene.json");
      GpuScene gpu(device, std::make_shared<const Scene>(loadScene(sceneFile)));
      for (int iterations = 0; iterations <= 5; ++iterations) {
        GraphDesc desc = GraphDesc::load(graphFile(key.second));
        Targets t = findTargets(desc);
        if (t.svgfPass.empty()) break;
        desc.setParam(t.svgfPass, "iterations", iterations);
        GraphOptions graphOptions;
        graphOptions.width = width;
        graphOptions.height = height;
        graphOptions.scene = &gpu;
        Graph graph(device, registry, *shaders, desc, graphOptions);
        std::vector<double> wall;
        for (int f = 0; f < 8; ++f) {
          auto start = std::chrono::steady_clock::now();
          graph.execute();
          std::chrono::duration<double, std::milli> ms = std::chrono::steady_clock::now() - start;
          if (f >= 2) wall.push_back(ms.count());
        }
        md << "| " << key.first << " | " << key.second << " | " << iterations << " | "
           << number(median(wall), "%.3f") << " |\n";
      }
    }
  } else {
    md << "No measured graph has an SVGF pass.\n";
  }
  if (!skipped.empty()) {
    md << "\n## Skipped graphs\n\n";
    for (const std::string& s : skipped) md << "- " << s << "\n";
  }

  std::ostringstream csv;
  csv << "scene,graph,frame,temporal_ldr,temporal_linear,relmse,flip,baseline_temporal_ldr,"
         "baseline_relmse,baseline_flip,svgf_ms,frame_ms\n";
  for (const Row& r : rows) {
    csv << r.scene << "," << r.graph << "," << r.frame << "," << number(r.temporalLdr, "%.6g")
        << "," << number(r.temporalLinear, "%.6g") << "," << number(r.relMse, "%.6g") << ","
        << number(r.flip, "%.6g") << "," << number(r.baseTemporalLdr, "%.6g") << ","
        << number(r.baseRelMse, "%.6g") << "," << number(r.baseFlip, "%.6g") << ","
        << number(r.svgfMs, "%.6g") << "," << number(r.frameMs, "%.6g") << "\n";
  }
  writeFileAtomically(out / "flicker.csv", csv.str());
  std::ostringstream stageCsv;
  stageCsv << "scene,graph,stage,ms\n";
  for (const auto& [key, medians] : stageMedians) {
    for (const auto& [stage, ms] : medians)
      stageCsv << key.first << "," << key.second << "," << stage << "," << ms << "\n";
  }
  writeFileAtomically(out / "flicker-stages.csv", stageCsv.str());

  std::filesystem::path python = venvPython();
  std::filesystem::path script = scriptPath("plot_flicker.py");
  std::string prefix = (out / "flicker").string();
  std::string command =
      python.string() + " " + script.string() + " " + prefix + ".csv " + prefix + " >&2";
  if (rows.empty()) {
    md << "\n(No graph ran, so there is nothing to plot.)\n";
  } else if (options.plot && std::filesystem::exists(python) && std::system(command.c_str()) == 0) {
    md << "\n## Plots\n\n![flicker and error over frames](flicker.png)\n";
  } else if (options.plot) {
    md << "\n(Plots need the project's Python environment: bash scripts/setup-python.sh.)\n";
  }
  md << "\nRegenerate with:\n\n```\nbuild/bin/guidegraph bench-flicker --graphs " << options.graphs
     << " --scenes " << options.scenes << " --size " << options.size << " --frames "
     << options.frames << " --reference-spp " << options.referenceSpp << " --out " << options.out
     << "\n```\n";
  writeFileAtomically(out / "flicker.md", md.str());
  std::fputs(md.str().c_str(), stdout);
  return reportValidation(device);
}

}  // namespace guidegraph::cli
