#include "graph_test.h"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <fstream>
#include <map>
#include <memory>
#include <sstream>

#include "guidegraph/device.h"
#include "guidegraph/error.h"
#include "guidegraph/format.h"
#include "guidegraph/gpu_scene.h"
#include "guidegraph/graph.h"
#include "guidegraph/registry.h"
#include "guidegraph/resource.h"
#include "guidegraph/scene.h"
#include "guidegraph/shader.h"

namespace guidegraph::cli {
namespace {

std::string fmt(const char* format, double v) {
  char text[64];
  std::snprintf(text, sizeof text, format, v);
  return text;
}

std::string sizeText(uint32_t w, uint32_t h) {
  return std::to_string(w) + "x" + std::to_string(h);
}

// A case made ready to render: its graph with the params applied and the checked outputs marked,
// and its scene on the device.
struct Prepared {
  const CaseSpec* spec = nullptr;
  GraphDesc desc;
  std::shared_ptr<const Scene> scene;
  GpuScene* gpuScene = nullptr;
  // Built on the first render; later seeds reuse it (Graph::setSeed and reset), since building
  // costs far more than a small frame.
  std::shared_ptr<Graph> graph;
};

struct Runner {
  Device& device;
  PassRegistry& registry;
  ShaderLibrary& shaders;
  std::map<std::string, std::pair<std::shared_ptr<const Scene>, std::unique_ptr<GpuScene>>> scenes;

  // Errors name the manifest and the case (the graph's own errors name the graph file too).
  Prepared prepare(const CaseSpec& c, const std::string& manifest,
                   const std::vector<std::string>& extraParams) {
    Prepared p;
    p.spec = &c;
    try {
      p.desc = GraphDesc::load(c.graph);
      applyParams(p.desc, c.params, registry);
      applyParams(p.desc, extraParams, registry);
      checkPassParams(p.desc, registry);
    } catch (const Error& e) {
      throw Error(manifest + ": " + c.where + " \"" + c.name + "\": " + e.what());
    }
    for (const CheckSpec& check : c.checks) {
      std::string pass = check.output.substr(0, check.output.find('.'));
      if (!p.desc.findPass(pass))
        throw Error(manifest + ": " + check.where +
                    ".output: expected \"pass.port\" of a pass in " + c.graph.string() +
                    ", got \"" + check.output + "\" (no pass '" + pass + "')");
      p.desc.markOutput(check.output);
    }
    if (!c.scene.empty()) {
      auto& entry = scenes[c.scene.string()];
      if (!entry.second) {
        entry.first = std::make_shared<const Scene>(loadScene(c.scene));
        entry.second = std::make_unique<GpuScene>(device, entry.first);
        printSceneWarnings(*entry.first, c.scene.string());
      }
      p.scene = entry.first;
      p.gpuScene = entry.second.get();
    }
    return p;
  }

  Image read(Graph& graph, const std::string& output) {
    Image image;
    if (graph.isBuffer(output)) {
      std::vector<uint8_t> bytes = readBufferBytes(device, graph.buffer(output));
      image.width = uint32_t(bytes.size() / 4);
      image.height = 1;
      image.channels = 1;
      image.pixels.resize(image.width);
      std::memcpy(image.pixels.data(), bytes.data(), image.width * 4);
      return image;
    }
    Texture& texture = graph.texture(output);
    image.width = texture.width;
    image.height = texture.height;
    image.channels = channelCount(texture.format);
    image.pixels = readTexture(device, texture);
    return image;
  }

  // Renders the case with one seed; per output in `outputs`, the mean of the last `average`
  // frames. Throws naming the case, output and seed on NaN or infinity.
  std::map<std::string, Image> render(Prepared& p, uint32_t seed,
                                      const std::vector<const CheckSpec*>& outputs,
                                      uint32_t average, bool* display = nullptr) {
    const CaseSpec& c = *p.spec;
    if (!p.graph) {
      GraphOptions options;
      options.width = c.width;
      options.height = c.height;
      options.seed = seed;
      options.scene = p.gpuScene;
      p.graph = std::make_shared<Graph>(device, registry, shaders, p.desc, options);
    }
    Graph& graph = *p.graph;
    graph.setSeed(seed);
    graph.reset();
    if (p.scene) graph.setCamera(p.scene->camera);
    std::map<std::string, Image> images;
    for (uint32_t f = 0; f < c.frames; ++f) {
      if (p.scene && c.animate) graph.setCamera(p.scene->cameraAt(float(f) / float(c.fps)));
      graph.execute();
      if (f + average < c.frames) continue;
      for (const CheckSpec* check : outputs) {
        Image frame = read(graph, check->output);
        Image& sum = images[check->output];
        if (sum.pixels.empty()) {
          sum = frame;
          continue;
        }
        for (size_t i = 0; i < sum.pixels.size(); ++i) sum.pixels[i] += frame.pixels[i];
      }
    }
    for (auto& [name, image] : images) {
      if (average > 1)
        for (float& v : image.pixels) v /= float(average);
      size_t bad = 0, first = 0;
      for (size_t i = 0; i < image.pixels.size(); ++i) {
        if (!std::isfinite(image.pixels[i]) && bad++ == 0) first = i;
      }
      if (bad) {
        size_t pixel = first / std::max(1u, image.channels);
        throw Error(c.where + " \"" + c.name + "\": output " + name + ", seed " +
                    std::to_string(seed) + ": " + std::to_string(bad) +
                    " value(s) are NaN or infinite (first at pixel (" +
                    std::to_string(pixel % image.width) + ", " +
                    std::to_string(pixel / image.width) + "))");
      }
    }
    if (display) {
      for (const CheckSpec* check : outputs)
        if (!graph.isBuffer(check->output))
          display[check - c.checks.data()] =
              graph.texture(check->output).format == Format::RGBA8Unorm;
    }
    return images;
  }
};

std::vector<const CheckSpec*> checksOf(const CaseSpec& c, bool statistical) {
  std::vector<const CheckSpec*> list;
  for (const CheckSpec& check : c.checks)
    if ((check.mode == CheckMode::Statistical) == statistical) list.push_back(&check);
  return list;
}

// What a golden was made from; a test compares the golden's record with its own.
Json caseInputs(const CaseSpec& c, const std::filesystem::path& manifestDir) {
  auto relative = [&](const std::filesystem::path& p) {
    return p.lexically_relative(manifestDir).generic_string();
  };
  Json inputs;
  inputs["graph"] = {{"file", relative(c.graph)}, {"hash", fileHash(c.graph)}};
  if (!c.scene.empty())
    inputs["scene"] = {{"file", relative(c.scene)}, {"hash", fileHash(c.scene)}};
  else
    inputs["scene"] = nullptr;
  inputs["params"] = c.params;
  inputs["size"] = sizeText(c.width, c.height);
  inputs["frames"] = c.frames;
  inputs["animate"] = c.animate;
  inputs["fps"] = c.fps;
  inputs["average_frames"] = c.averageFrames;
  inputs["deterministic_seed"] = c.deterministicSeed;
  return inputs;
}

// The first difference between two JSON values, as "path: expected A, got B", or "".
std::string firstDifference(const Json& golden, const Json& now, const std::string& path) {
  if (golden.is_object() && now.is_object()) {
    for (const auto& [key, value] : golden.items()) {
      if (!now.contains(key)) return path + "." + key + ": the golden has it, this run does not";
      std::string d = firstDifference(value, now[key], path + "." + key);
      if (!d.empty()) return d;
    }
    for (const auto& [key, value] : now.items())
      if (!golden.contains(key)) return path + "." + key + ": this run has it, the golden does not";
    return "";
  }
  if (golden == now) return "";
  return path + ": expected " + golden.dump() + " (the golden's), got " + now.dump() + " (now)";
}

Json readJson(const std::filesystem::path& file) {
  std::ifstream in(file);
  if (!in) throw Error(file.string() + ": missing");
  std::stringstream text;
  text << in.rdbuf();
  try {
    return Json::parse(text.str());
  } catch (const std::exception& e) {
    throw Error(file.string() + ": not valid JSON: " + e.what());
  }
}

Image loadGoldenImage(const std::filesystem::path& file, const CaseSpec& c, uint32_t channels) {
  if (!std::filesystem::exists(file)) throw Error(file.string() + ": missing (the golden's image)");
  Image image = loadImage(file);
  (void)c;
  (void)channels;
  return image;
}

// Images from EXR come back with 4 channels when written with fewer? Keep the channels that
// were written: compare on the smaller count.
void matchChannels(Image& image, uint32_t channels) {
  if (image.channels == channels) return;
  Image out;
  out.width = image.width;
  out.height = image.height;
  out.channels = channels;
  out.pixels.resize(size_t(out.width) * out.height * channels, 0.0f);
  for (size_t i = 0; i < size_t(out.width) * out.height; ++i)
    for (uint32_t k = 0; k < channels && k < image.channels; ++k)
      out.pixels[i * channels + k] = image.pixels[i * image.channels + k];
  image = std::move(out);
}

Image meanImage(const std::vector<Image>& images) {
  Image mean = images.front();
  for (size_t s = 1; s < images.size(); ++s)
    for (size_t i = 0; i < mean.pixels.size(); ++i) mean.pixels[i] += images[s].pixels[i];
  for (float& v : mean.pixels) v /= float(images.size());
  return mean;
}

// Statistical outputs over `count` seeds from `base`: per output the per-seed block samples and
// the mean image.
struct SeedRuns {
  std::map<std::string, std::vector<std::vector<double>>> samples;
  std::map<std::string, Image> mean;
};

SeedRuns runSeeds(Runner& runner, Prepared& p, uint32_t base, uint32_t count, bool* display) {
  SeedRuns runs;
  std::vector<const CheckSpec*> stat = checksOf(*p.spec, true);
  std::map<std::string, std::vector<Image>> images;
  for (uint32_t i = 0; i < count; ++i) {
    auto rendered = runner.render(p, base + i, stat, p.spec->averageFrames, display);
    for (const CheckSpec* check : stat) {
      Image& image = rendered[check->output];
      runs.samples[check->output].push_back(blockSamples(image, check->block));
      images[check->output].push_back(std::move(image));
    }
  }
  for (auto& [name, list] : images) runs.mean[name] = meanImage(list);
  return runs;
}

std::string goldenFile(const std::filesystem::path& dir, const std::string& output,
                       const char* ext) {
  return (dir / (outputStem(output) + ext)).string();
}

// --update: renders the golden of one case and writes it; returns what changed against the old.
std::string updateCase(Runner& runner, const Manifest& m, Prepared& p) {
  const CaseSpec& c = *p.spec;
  std::filesystem::path dir = m.goldens / c.name;
  std::filesystem::create_directories(dir);
  std::vector<std::string> changes;
  Json outputs = Json::object();
  bool display[64] = {};
  std::map<std::string, Image> deterministic;
  if (c.hasDeterministic())
    deterministic = runner.render(p, c.deterministicSeed, checksOf(c, false), 1, display);
  SeedRuns runs;
  if (c.hasStatistical()) runs = runSeeds(runner, p, c.goldenSeedBase, c.goldenSeeds, display);
  for (const CheckSpec& check : c.checks) {
    std::string image = goldenFile(dir, check.output, ".exr");
    Json entry = {{"mode", modeName(check.mode)},
                  {"image", std::filesystem::path(image).filename().string()}};
    std::string change = "new";
    if (check.mode != CheckMode::Statistical) {
      Image& now = deterministic.at(check.output);
      if (std::filesystem::exists(image)) {
        Image old = loadImage(image);
        matchChannels(old, now.channels);
        if (old.width != now.width || old.height != now.height) {
          change =
              "size " + sizeText(old.width, old.height) + " -> " + sizeText(now.width, now.height);
        } else {
          double maxAbs = 0;
          for (size_t i = 0; i < now.pixels.size(); ++i)
            maxAbs = std::max(maxAbs, double(std::fabs(now.pixels[i] - old.pixels[i])));
          change = maxAbs == 0 ? "unchanged" : "max |difference| " + fmt("%.3g", maxAbs);
        }
      }
      saveImage(image, now);
    } else {
      BlockStats stats = blockStats(runs.samples.at(check.output), c.width, c.height, check.block);
      std::string blocks = goldenFile(dir, check.output, ".blocks");
      if (std::filesystem::exists(blocks)) {
        try {
          BlockStats old = readBlockStats(blocks);
          if (old.blocks.size() != stats.blocks.size()) {
            change = "block layout changed";
          } else {
            CheckResult r;
            judgeStatistical(check, stats, old, r);
            double largest = 0;
            for (size_t b = 0; b < stats.blocks.size(); ++b) {
              double scale = std::max(std::fabs(old.blocks[b].mean), 1e-6);
              largest =
                  std::max(largest, std::fabs(stats.blocks[b].mean - old.blocks[b].mean) / scale);
            }
            change = std::string(r.passed ? "no significant change" : "changed") + " (" +
                     r.summary + "; largest block-mean change " + fmt("%.2f%%", 100 * largest) +
                     ")";
          }
        } catch (const Error& e) {
          change = std::string("old golden unreadable: ") + e.what();
        }
      }
      saveImage(image, runs.mean.at(check.output));
      writeBlockStats(blocks, stats);
      entry["blocks"] = std::filesystem::path(blocks).filename().string();
      entry["block"] = check.block;
    }
    entry["display"] = display[&check - &c.checks[0]];
    outputs[check.output] = entry;
    changes.push_back(check.output + ": " + change);
  }
  Json golden;
  golden["format"] = 1;
  golden["case"] = c.name;
  golden["device"] = runner.device.name();
  golden["inputs"] = caseInputs(c, m.file.parent_path());
  golden["golden_seeds"] = c.goldenSeeds;
  golden["golden_seed_base"] = c.goldenSeedBase;
  golden["outputs"] = outputs;
  writeFileAtomically(dir / "golden.json", golden.dump(2) + "\n");
  std::string text;
  for (const std::string& s : changes) text += (text.empty() ? "" : "; ") + s;
  return text;
}

// A test run of one case against its golden.
void testCase(Runner& runner, const Manifest& m, Prepared& p, int64_t seedBase,
              CaseResult& result) {
  const CaseSpec& c = *p.spec;
  std::filesystem::path dir = m.goldens / c.name;
  std::filesystem::path goldenJson = dir / "golden.json";
  if (!std::filesystem::exists(goldenJson))
    throw Error(goldenJson.string() + ": missing golden of case \"" + c.name +
                "\": run guidegraph test " + m.file.string() + " --update --filter " + c.name);
  Json golden = readJson(goldenJson);
  const std::string g = goldenJson.string();
  if (!golden.contains("device") || golden["device"] != runner.device.name())
    throw Error(g + ": device: expected " + runner.device.name() + " (this run's), got " +
                golden.value("device", Json("nothing")).dump() +
                ": goldens are per device; make this device's with --update into another "
                "goldens folder");
  std::string d = firstDifference(golden.value("inputs", Json::object()),
                                  caseInputs(c, m.file.parent_path()), "inputs");
  if (!d.empty())
    throw Error(g + ": " + d + ": the golden was made from other inputs; run guidegraph test " +
                m.file.string() + " --update --filter " + c.name);
  const Json& outputs = golden.value("outputs", Json::object());
  for (const CheckSpec& check : c.checks) {
    if (!outputs.contains(check.output) ||
        outputs[check.output].value("mode", "") != std::string(modeName(check.mode)))
      throw Error(g + ": outputs." + check.output + ": expected a " + modeName(check.mode) +
                  " golden (" + m.file.string() + ": " + check.where + "), got " +
                  (outputs.contains(check.output) ? outputs[check.output].value("mode", "?")
                                                  : std::string("none")) +
                  "; run --update");
  }
  bool display[64] = {};
  std::map<std::string, Image> deterministic;
  if (c.hasDeterministic())
    deterministic = runner.render(p, c.deterministicSeed, checksOf(c, false), 1, display);
  SeedRuns runs;
  if (c.hasStatistical()) runs = runSeeds(runner, p, uint32_t(seedBase), c.seeds, display);
  for (const CheckSpec& check : c.checks) {
    CheckResult r;
    r.spec = &check;
    r.display = display[&check - &c.checks[0]];
    std::string imageFile = goldenFile(dir, check.output, ".exr");
    r.result = check.mode == CheckMode::Statistical ? runs.mean.at(check.output)
                                                    : deterministic.at(check.output);
    r.reference = loadGoldenImage(imageFile, c, r.result.channels);
    matchChannels(r.reference, r.result.channels);
    if (r.reference.width != r.result.width || r.reference.height != r.result.height)
      throw Error(imageFile + ": size: expected " + sizeText(r.result.width, r.result.height) +
                  " (this run's " + check.output + "), got " +
                  sizeText(r.reference.width, r.reference.height) + "; run --update");
    if (check.mode != CheckMode::Statistical) {
      judgeDeterministic(check, r);
    } else {
      std::string blocksFile = goldenFile(dir, check.output, ".blocks");
      if (!std::filesystem::exists(blocksFile))
        throw Error(blocksFile + ": missing (the golden's block statistics); run --update");
      BlockStats gold = readBlockStats(blocksFile);
      if (gold.width != c.width || gold.height != c.height || gold.block != check.block)
        throw Error(blocksFile + ": layout: expected " + sizeText(c.width, c.height) +
                    " in blocks of " + std::to_string(check.block) + ", got " +
                    sizeText(gold.width, gold.height) + " in blocks of " +
                    std::to_string(gold.block) + "; run --update");
      BlockStats now = blockStats(runs.samples.at(check.output), c.width, c.height, check.block);
      judgeStatistical(check, now, gold, r);
    }
    if (!r.passed && result.status == CaseResult::Status::Pass) {
      result.status = CaseResult::Status::Fail;
      result.message = check.output + ": " + r.summary;
    }
    result.checks.push_back(std::move(r));
  }
}

}  // namespace

void judgeDeterministic(const CheckSpec& spec, CheckResult& r) {
  const auto &a = r.result.pixels, &b = r.reference.pixels;
  size_t differing = 0;
  double maxAbs = 0, sumAbs = 0, sumSq = 0, sumRel = 0;
  for (size_t i = 0; i < a.size(); ++i) {
    double d = double(a[i]) - double(b[i]);
    if (std::memcmp(&a[i], &b[i], sizeof(float)) != 0) ++differing;
    maxAbs = std::max(maxAbs, std::fabs(d));
    sumAbs += std::fabs(d);
    sumSq += d * d;
    sumRel += d * d / (double(b[i]) * b[i] + 1e-2);
  }
  double n = std::max<double>(1, a.size());
  if (spec.mode == CheckMode::Exact) {
    r.passed = differing == 0;
    r.summary = r.passed ? "identical"
                         : std::to_string(differing) + " of " + std::to_string(a.size()) +
                               " values differ (max |difference| " + fmt("%.3g", maxAbs) + ")";
    return;
  }
  double value = spec.metric == "max_abs"    ? maxAbs
                 : spec.metric == "mean_abs" ? sumAbs / n
                 : spec.metric == "rmse"     ? std::sqrt(sumSq / n)
                                             : sumRel / n;
  r.passed = value <= spec.bound;
  r.summary = spec.metric + " " + fmt("%.3g", value) + (r.passed ? " <= " : " > ") +
              fmt("%.3g", spec.bound);
}

void judgeStatistical(const CheckSpec& spec, const BlockStats& test, const BlockStats& golden,
                      CheckResult& r) {
  r.blocksX = test.blocksX;
  r.blocksY = test.blocksY;
  r.block = test.block;
  const size_t count = test.blocks.size();
  std::vector<double> p;
  for (size_t b = 0; b < count; ++b) p.push_back(stats::welch(test.blocks[b], golden.blocks[b]).p);
  stats::PooledRatio ratio;
  if (spec.maxVarianceRatio > 0) {
    ratio =
        stats::pooledVarianceRatio(test.blocks, golden.blocks, spec.maxVarianceRatio, spec.alpha);
    p.push_back(ratio.p);
  }
  std::vector<double> adjusted = stats::holmAdjust(p);
  r.blockP.assign(adjusted.begin(), adjusted.begin() + count);
  r.blockVarianceRatio.clear();
  for (size_t b = 0; b < count; ++b) {
    double gv = golden.blocks[b].variance;
    r.blockVarianceRatio.push_back(gv > 0 ? test.blocks[b].variance / gv
                                          : (test.blocks[b].variance > 0 ? INFINITY : 1.0));
  }
  size_t failing = 0, worst = 0;
  for (size_t b = 0; b < count; ++b) {
    if (adjusted[b] <= spec.alpha) ++failing;
    if (adjusted[b] < adjusted[worst]) worst = b;
  }
  bool varianceFails = spec.maxVarianceRatio > 0 && adjusted.back() <= spec.alpha;
  r.passed = failing == 0 && !varianceFails;
  const auto& t = test.blocks[worst];
  const auto& g = golden.blocks[worst];
  double change = std::fabs(g.mean) > 0 ? (t.mean - g.mean) / std::fabs(g.mean) : 0.0;
  r.summary = std::to_string(failing) + "/" + std::to_string(count) + " blocks differ in mean";
  r.summary += " (smallest adjusted p " + fmt("%.3g", adjusted[worst]) + " at block (" +
               std::to_string(worst % test.blocksX) + ", " + std::to_string(worst / test.blocksX) +
               "), mean " + fmt("%+.2f%%", 100 * change) + ")";
  if (spec.maxVarianceRatio > 0) {
    r.summary += "; variance ratio " + fmt("%.3f", ratio.ratio) + " [" + fmt("%.3f", ratio.low) +
                 ", " + fmt("%.3f", ratio.high) + "]" + (varianceFails ? " > " : " within ") +
                 fmt("%.3g", spec.maxVarianceRatio) + " (adjusted p " +
                 fmt("%.3g", adjusted.back()) + ")";
  }
  r.summary += ", alpha " + fmt("%.3g", spec.alpha);
}

int graphTest(const CommonOptions& common, const TestOptions& options) {
  Manifest manifest = loadManifest(options.manifest);
  std::vector<const CaseSpec*> cases;
  for (const CaseSpec& c : manifest.cases)
    if (options.filter.empty() || matchesFilter(options.filter, c.name)) cases.push_back(&c);
  if (cases.empty()) {
    std::string names;
    for (const CaseSpec& c : manifest.cases) names += (names.empty() ? "" : ", ") + c.name;
    throw Error("--filter '" + options.filter + "': matches no case of " + options.manifest +
                " (cases: " + names + ")");
  }
  for (const CaseSpec* c : cases) {
    for (const CheckSpec& check : c->checks)
      if (&check - &c->checks[0] >= 64)
        throw Error(options.manifest + ": " + check.where + ": at most 64 checks per case");
  }
  Device device(deviceOptions(common));
  PassRegistry registry;
  loadPlugins(registry, common);
  auto shaders = ShaderLibrary::createDefault();
  Runner runner{device, registry, *shaders, {}};
  // Every case is prepared (graph, params, outputs, scene) before any renders, so a bad case
  // fails the run at once.
  std::vector<Prepared> prepared;
  for (const CaseSpec* c : cases) {
    prepared.push_back(runner.prepare(*c, options.manifest, options.params));
  }
  std::vector<CaseResult> results;
  int failures = 0;
  if (options.update && (options.repeat > 1 || !options.params.empty()))
    throw Error("--update: not with --repeat or --param (goldens come from the manifest alone)");
  for (Prepared& p : prepared) {
    for (uint32_t run = 0; run < options.repeat; ++run) {
      CaseResult result;
      result.spec = p.spec;
      auto start = std::chrono::steady_clock::now();
      std::string note;
      try {
        if (options.update) {
          note = updateCase(runner, manifest, p);
        } else {
          int64_t base = options.seedBase >= 0 ? options.seedBase : int64_t(p.spec->seedBase);
          testCase(runner, manifest, p, base + int64_t(run) * p.spec->seeds, result);
        }
      } catch (const Error& e) {
        result.status = CaseResult::Status::Error;
        result.message = e.what();
      }
      result.seconds =
          std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
      const char* status = result.status == CaseResult::Status::Pass
                               ? (options.update ? "UPDATED" : "PASS")
                           : result.status == CaseResult::Status::Fail ? "FAIL"
                                                                       : "ERROR";
      std::printf("%-7s %s (%.1f s)\n", status, p.spec->name.c_str(), result.seconds);
      if (options.update && result.status == CaseResult::Status::Pass)
        std::printf("        %s\n", note.c_str());
      for (const CheckResult& r : result.checks)
        std::printf("        %s %s [%s]: %s\n", r.passed ? "ok  " : "FAIL", r.spec->output.c_str(),
                    modeName(r.spec->mode), r.summary.c_str());
      if (result.status == CaseResult::Status::Error)
        std::fprintf(stderr, "guidegraph: %s\n", result.message.c_str());
      if (result.status != CaseResult::Status::Pass) ++failures;
      std::fflush(stdout);
      results.push_back(std::move(result));
    }
    p.graph.reset();  // its memory, before the next case's
  }
  if (options.repeat > 1) {
    for (const Prepared& p : prepared) {
      size_t failed = 0, runs = 0;
      for (const CaseResult& r : results) {
        if (r.spec != p.spec) continue;
        ++runs;
        failed += r.status != CaseResult::Status::Pass;
      }
      std::printf("%s: failed %zu of %zu runs (%.1f%%)\n", p.spec->name.c_str(), failed, runs,
                  100.0 * double(failed) / double(std::max<size_t>(runs, 1)));
    }
  }
  std::string suite = std::filesystem::path(options.manifest).stem().string();
  if (!options.junit.empty()) writeJUnit(options.junit, suite, results);
  if (!options.report.empty())
    writeMarkdownReport(options.report, options.manifest, results, device.name());
  std::printf("%s: %zu case(s), %d %s\n", options.manifest.c_str(), results.size(), failures,
              options.update ? "not updated" : "failed");
  int validation = reportValidation(device);
  return failures ? 1 : validation;
}

}  // namespace guidegraph::cli
