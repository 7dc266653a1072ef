// `guidegraph bench-ceiling SPEC.json`: how much variance each guiding model could remove at
// best, per scene, and how much of that the online training reaches. Per pixel the first
// bounce is probed with uniform directions (GuidedPathTrace firstBounce "uniform", its `probe`
// buffer); ceiling_fit.h fits each model to one half of the samples and scores it on the other.
// The trained mixtures of each online configuration are read back and scored on the same
// samples. Variance only: no reference, no FLIP.
#include <algorithm>
#include <atomic>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <fstream>
#include <set>
#include <sstream>
#include <thread>

#include "ceiling_fit.h"
#include "commands.h"
#include "common/all_passes.h"
#include "guidegraph/device.h"
#include "guidegraph/error.h"
#include "guidegraph/gpu_scene.h"
#include "guidegraph/graph.h"
#include "guidegraph/image_io.h"
#include "guidegraph/registry.h"
#include "guidegraph/resource.h"

namespace guidegraph::cli {
namespace {

struct CeilingConfig {
  std::string name, graph;
  std::vector<std::string> params;
};

struct CeilingSpec {
  std::string name = "ceiling", description;
  uint32_t width = 160, height = 90;
  uint32_t probeFrames = 512, maxBounces = 4, trainFrames = 32, seed = 0;
  // Pooled fits: the neighbours in a fitWindow x fitWindow window with the pixel's surface
  // lend their samples (1: per-pixel fits only).
  uint32_t fitWindow = 5;
  std::vector<uint32_t> crop;  // x, y, w, h; empty: no crop
  std::vector<std::string> scenes;
  std::vector<CeilingConfig> configs;
};

uint32_t unsignedField(const Json& j, const std::string& where, uint32_t lo, uint32_t hi) {
  if (!j.is_number_integer() || j.get<int64_t>() < int64_t(lo) || j.get<int64_t>() > int64_t(hi))
    throw Error(where + ": expected an integer in [" + std::to_string(lo) + ", " +
                std::to_string(hi) + "], got " + j.dump());
  return j.get<uint32_t>();
}

std::string stringField(const Json& j, const std::string& where) {
  if (!j.is_string()) throw Error(where + ": expected a string, got " + j.dump());
  return j.get<std::string>();
}

std::vector<std::string> stringArray(const Json& j, const std::string& where) {
  if (!j.is_array()) throw Error(where + ": expected an array of strings, got " + j.dump());
  std::vector<std::string> out;
  for (size_t i = 0; i < j.size(); ++i)
    out.push_back(stringField(j[i], where + "[" + std::to_string(i) + "]"));
  return out;
}

std::filesystem::path sceneFile(const std::string& name) {
  if (name.find('/') != std::string::npos || name.ends_with(".json")) return name;
  return std::filesystem::path(graphsDir()) / ".." / "samples" / "scenes" / (name + ".scene.json");
}

CeilingSpec loadCeilingSpec(const std::filesystem::path& file) {
  std::string f = file.string();
  std::ifstream in(file);
  if (!in) throw Error(f + ": cannot open bench spec");
  Json j;
  try {
    j = Json::parse(in);
  } catch (const Json::parse_error& e) {
    throw Error(f + ": " + e.what());
  }
  if (!j.is_object()) throw Error(f + ": expected a JSON object");
  static const std::set<std::string> known{"name",       "description", "size",   "probeFrames",
                                           "maxBounces", "trainFrames", "seed",   "crop",
                                           "fitWindow",  "scenes",      "configs"};
  for (const auto& [key, v] : j.items()) {
    if (!known.count(key)) throw Error(f + ": " + key + ": unknown field");
  }
  CeilingSpec s;
  s.name = file.stem().string();
  if (j.contains("name")) s.name = stringField(j["name"], f + ": name");
  if (j.contains("description")) s.description = stringField(j["description"], f + ": description");
  if (j.contains("size")) {
    if (!j["size"].is_array() || j["size"].size() != 2)
      throw Error(f + ": size: expected [width, height], got " + j["size"].dump());
    s.width = unsignedField(j["size"][0], f + ": size[0]", 1, 8192);
    s.height = unsignedField(j["size"][1], f + ": size[1]", 1, 8192);
  }
  if (j.contains("probeFrames"))
    s.probeFrames = unsignedField(j["probeFrames"], f + ": probeFrames", 16, 65536);
  if (s.probeFrames % 2)
    throw Error(f + ": probeFrames: expected an even number (the samples are split in halves)");
  if (j.contains("maxBounces"))
    s.maxBounces = unsignedField(j["maxBounces"], f + ": maxBounces", 1, 64);
  if (j.contains("trainFrames"))
    s.trainFrames = unsignedField(j["trainFrames"], f + ": trainFrames", 1, 100000);
  if (j.contains("seed")) s.seed = unsignedField(j["seed"], f + ": seed", 0, 0xffffffffu);
  if (j.contains("fitWindow")) {
    s.fitWindow = unsignedField(j["fitWindow"], f + ": fitWindow", 1, 9);
    if (s.fitWindow % 2 == 0) throw Error(f + ": fitWindow: expected an odd number (1, 3, 5, ...)");
  }
  if (uint64_t(s.width) * s.height * s.probeFrames * sizeof(ceiling::Sample) > (uint64_t(4) << 30))
    throw Error(f + ": size x probeFrames: more than 4 GiB of samples; lower one of them");
  if (j.contains("crop")) {
    const Json& c = j["crop"];
    if (!c.is_array() || c.size() != 4)
      throw Error(f + ": crop: expected [x, y, width, height], got " + c.dump());
    for (size_t i = 0; i < 4; ++i)
      s.crop.push_back(unsignedField(c[i], f + ": crop[" + std::to_string(i) + "]", 0, 8192));
    if (s.crop[2] == 0 || s.crop[3] == 0 || s.crop[0] + s.crop[2] > s.width ||
        s.crop[1] + s.crop[3] > s.height)
      throw Error(f + ": crop: the box must be non-empty and lie inside the size " +
                  std::to_string(s.width) + "x" + std::to_string(s.height));
  }
  if (!j.contains("scenes")) throw Error(f + ": scenes: missing (expected an array of names)");
  s.scenes = stringArray(j["scenes"], f + ": scenes");
  if (s.scenes.empty()) throw Error(f + ": scenes: expected at least one scene");
  for (size_t i = 0; i < s.scenes.size(); ++i) {
    if (!std::filesystem::exists(sceneFile(s.scenes[i])))
      throw Error(f + ": scenes[" + std::to_string(i) + "]: no scene '" + s.scenes[i] +
                  "' (looked for " + sceneFile(s.scenes[i]).lexically_normal().string() + ")");
  }
  if (j.contains("configs")) {
    if (!j["configs"].is_array()) throw Error(f + ": configs: expected an array of objects");
    std::set<std::string> names;
    for (size_t i = 0; i < j["configs"].size(); ++i) {
      const Json& c = j["configs"][i];
      std::string path = f + ": configs[" + std::to_string(i) + "]";
      if (!c.is_object())
        throw Error(path + ": expected an object {\"name\", \"graph\", \"params\"}");
      for (const auto& [key, v] : c.items()) {
        if (key != "name" && key != "graph" && key != "params")
          throw Error(path + "." + key + ": unknown field (expected name, graph, params)");
      }
      CeilingConfig config;
      if (!c.contains("name")) throw Error(path + ".name: missing");
      config.name = stringField(c["name"], path + ".name");
      if (config.name.empty() || !names.insert(config.name).second)
        throw Error(path + ".name: '" + config.name + "' is empty or used twice");
      config.graph = c.contains("graph") ? stringField(c["graph"], path + ".graph") : "pg.json";
      if (!std::filesystem::exists(std::filesystem::path(graphsDir()) / config.graph))
        throw Error(path + ".graph: no graph '" + config.graph + "' in " + graphsDir());
      if (c.contains("params")) config.params = stringArray(c["params"], path + ".params");
      s.configs.push_back(config);
    }
  }
  return s;
}

double seconds(std::chrono::steady_clock::time_point since) {
  return std::chrono::duration<double>(std::chrono::steady_clock::now() - since).count();
}

std::string number(const std::optional<double>& v, const char* format = "%.2f") {
  if (!v) return "—";
  char text[32];
  std::snprintf(text, sizeof text, format, *v);
  return text;
}

std::string csvNumber(const std::optional<double>& v) {
  if (!v) return "";
  char text[32];
  std::snprintf(text, sizeof text, "%.6g", *v);
  return text;
}

double medianOf(std::vector<double> v) {
  return median(std::move(v));
}

}  // namespace

void checkCeilingSpec(const std::filesystem::path& specFile, PassRegistry& registry) {
  CeilingSpec spec = loadCeilingSpec(specFile);
  for (size_t i = 0; i < spec.configs.size(); ++i) {
    const CeilingConfig& config = spec.configs[i];
    try {
      GraphDesc desc = GraphDesc::load(std::filesystem::path(graphsDir()) / config.graph);
      applyParams(desc, config.params, registry);
      checkPassParams(desc, registry);
    } catch (const Error& e) {
      throw Error(specFile.string() + ": configs[" + std::to_string(i) + "] (" + config.name +
                  "): " + e.what());
    }
  }
}

int benchCeiling(const CommonOptions& common, const std::string& specFile,
                 const std::string& outDir) {
  using namespace ceiling;
  auto started = std::chrono::steady_clock::now();
  CeilingSpec spec = loadCeilingSpec(specFile);
  Device device(deviceOptions(common));
  PassRegistry registry;
  registerAllPasses(registry);
  loadPlugins(registry, common);
  auto shaders = ShaderLibrary::createDefault();
  std::filesystem::path out(outDir);
  std::filesystem::create_directories(out);

  const uint32_t w = spec.width, h = spec.height, frames = spec.probeFrames;
  const size_t pixels = size_t(w) * h;
  std::vector<std::string> modelNames = ceilingModelNames(int(spec.fitWindow));
  const size_t fittedModels = modelNames.size();
  for (const CeilingConfig& c : spec.configs) modelNames.push_back("online:" + c.name);
  // The ceiling online configurations are compared with: lobe1-var, pooled if there are pooled
  // fits (its per-pixel fit has far fewer samples to go on).
  const size_t lobe1Var = spec.fitWindow > 1 ? kPerPixelModels + 1 : 2;
  const std::string ceilingName = modelNames[lobe1Var];
  std::vector<bool> cropMask;
  if (!spec.crop.empty()) {
    cropMask.assign(pixels, false);
    for (uint32_t y = spec.crop[1]; y < spec.crop[1] + spec.crop[3]; ++y)
      for (uint32_t x = spec.crop[0]; x < spec.crop[0] + spec.crop[2]; ++x)
        cropMask[size_t(y) * w + x] = true;
  }

  std::ostringstream md, csv, summary;
  std::string command = "build/bin/guidegraph bench-ceiling " + specFile + " --out " + outDir;
  md << "# " << spec.name << "\n\n"
     << (spec.description.empty() ? "" : spec.description + "\n\n") << "Regenerate with:\n\n```\n"
     << command << "\n```\n\nDevice: " << device.name() << ". Size " << w << "x" << h << "; "
     << frames << " uniform probe samples per pixel (" << frames / 2
     << " to fit, the other half to score, both ways), paths of " << spec.maxBounces
     << " bounces; online configurations after " << spec.trainFrames
     << " training frames at the same static camera. "
     << (spec.fitWindow > 1 ? "Pooled fits (`/" + std::to_string(spec.fitWindow) + "x" +
                                  std::to_string(spec.fitWindow) +
                                  "`) add up to 1024 samples of the neighbours in that window "
                                  "that show the same surface. "
                            : std::string())
     << "Variance only: no reference, no FLIP.\n";
  csv << "scene,model,region,pixels,ratio,median_ratio,ratio_fit_half,fraction_of_ceiling,"
         "fraction_of_ceiling_fit_half,ratio_over_ceiling\n";

  for (const std::string& sceneName : spec.scenes) {
    auto sceneStart = std::chrono::steady_clock::now();
    auto scene = std::make_shared<const Scene>(loadScene(sceneFile(sceneName)));
    GpuScene gpu(device, scene);
    GraphOptions options;
    options.width = w;
    options.height = h;
    options.seed = spec.seed;
    options.scene = &gpu;

    // 1. The probe: every frame a new uniform direction per pixel (the frame index seeds it).
    std::vector<Sample> samples(pixels * frames);
    std::vector<float> roughness(pixels, 1.0f);
    std::vector<Vec3> normals(pixels), positions(pixels);
    Vec3 camera;
    {
      GraphDesc desc = GraphDesc::load(std::filesystem::path(graphsDir()) / "pt.json");
      applyParams(desc,
                  {"trace.firstBounce=uniform", "trace.vplMisWeighted=true",
                   "trace.maxBounces=" + std::to_string(spec.maxBounces)},
                  registry);
      for (const char* port : {"specRough", "normW", "posW"})
        desc.outputs.push_back({"gbuffer", port, "bench-ceiling output"});
      Graph probe(device, registry, *shaders, desc, options);
      for (uint32_t f = 0; f < frames; ++f) {
        probe.execute();
        std::vector<float> values = readBuffer<float>(device, probe.buffer("trace.probe"));
        if (values.size() < pixels * 12)
          throw Error("trace.probe: smaller than 48 bytes per pixel");
        for (size_t p = 0; p < pixels; ++p) {
          const float* v = &values[p * 12];  // GuidedPathTrace.comp's three vec4
          samples[p * frames + f] = {v[0], v[1], v[2], v[3], v[4], v[5],
                                     v[6], v[7], v[8], v[9], v[10]};
        }
      }
      std::vector<float> specRough = readTexture(device, probe.texture("gbuffer.specRough"));
      std::vector<float> normW = readTexture(device, probe.texture("gbuffer.normW"));
      std::vector<float> posW = readTexture(device, probe.texture("gbuffer.posW"));
      for (size_t p = 0; p < pixels; ++p) {
        roughness[p] = specRough[p * 4 + 1];
        const float* n = &normW[p * 4];
        double length = std::sqrt(double(n[0]) * n[0] + double(n[1]) * n[1] + double(n[2]) * n[2]);
        if (length > 0) normals[p] = {n[0] / length, n[1] / length, n[2] / length};
        positions[p] = {posW[p * 4], posW[p * 4 + 1], posW[p * 4 + 2]};
      }
      camera = {probe.camera().position.x, probe.camera().position.y, probe.camera().position.z};
    }
    double probeSeconds = seconds(sceneStart);

    // 2. The online configurations' trained mixtures, as the trace would use them.
    auto trainStart = std::chrono::steady_clock::now();
    std::vector<std::vector<Model>> online(pixels, std::vector<Model>(spec.configs.size()));
    struct OnlineInfo {
      size_t used = 0;
      double medianPi = 0;
    };
    std::vector<OnlineInfo> onlineInfo(spec.configs.size());
    size_t smooth = 0;
    float minRoughness = 0.05f;
    for (size_t c = 0; c < spec.configs.size(); ++c) {
      const CeilingConfig& config = spec.configs[c];
      GraphDesc desc = GraphDesc::load(std::filesystem::path(graphsDir()) / config.graph);
      applyParams(desc, config.params, registry);
      bool hasTrain = false, hasTrace = false;
      for (const GraphDesc::Pass& p : desc.passes) {
        hasTrain = hasTrain ||
                   (p.name == "train" && (p.type == "MixtureTrain" || p.type == "MixtureUpdate"));
        hasTrace = hasTrace || (p.name == "trace" && p.type == "GuidedPathTrace");
      }
      if (!hasTrain || !hasTrace)
        throw Error(specFile + ": configs[" + std::to_string(c) + "].graph: " + config.graph +
                    " needs a GuidedPathTrace 'trace' and a MixtureTrain or MixtureUpdate 'train'");
      desc.outputs.push_back({"train", "mixtureMoments", "bench-ceiling output"});
      desc.outputs.push_back({"train", "mixtureState", "bench-ceiling output"});
      // Another seed: the training's random streams must not repeat the probe's, which scores
      // the trained lobes.
      GraphOptions trainOptions = options;
      trainOptions.seed = spec.seed + 1;
      Graph graph(device, registry, *shaders, desc, trainOptions);
      for (uint32_t f = 0; f < spec.trainFrames; ++f) graph.execute();
      Texture& momentsTexture = graph.texture("train.mixtureMoments");
      size_t layers = std::max<size_t>(momentsTexture.layers, 1);
      std::vector<float> moments = readTexture(device, momentsTexture);
      std::vector<float> state = readTexture(device, graph.texture("train.mixtureState"));
      if (moments.size() < pixels * 4 * layers || state.size() < pixels * 4 * layers)
        throw Error(config.graph + ": train.mixtureMoments/State: not 4 floats per pixel and lobe");
      const Params& trace = graph.pass("trace").params();
      bool guiding = trace.getBool("guiding");
      minRoughness = trace.getFloat("guidingMinRoughness");
      std::vector<double> pis;
      for (size_t p = 0; p < pixels; ++p) {
        // As GuidedPathTrace.comp: every lobe (array layer) finite and trained an epoch, their
        // weights summing to (0, 1], on a material rough enough; else the BRDF alone.
        if (!guiding || roughness[p] < minRoughness) continue;
        Model model;
        bool usable = true;
        float total = 0.0f;
        for (size_t l = 0; l < layers; ++l) {
          const float* m = &moments[(l * pixels + p) * 4];
          const float* s = &state[(l * pixels + p) * 4];
          for (int i = 0; i < 4; ++i) usable = usable && std::isfinite(m[i]) && std::isfinite(s[i]);
          usable = usable && s[2] >= 1.0f;
          model.lobes.push_back(lobeFromMoments(m, s[0], s[1]));
          total += float(model.lobes.back().weight);
        }
        if (!usable || !(total > 0.0f) || total > 1.0f) continue;
        online[p][c] = std::move(model);
        ++onlineInfo[c].used;
        pis.push_back(total);
      }
      onlineInfo[c].medianPi = medianOf(pis);
    }
    double trainSeconds = seconds(trainStart);

    // 3. Fit and score, pixels shared among the cores.
    auto fitStart = std::chrono::steady_clock::now();
    std::vector<PixelResult> results(pixels);
    std::atomic<size_t> next{0};
    // Each pixel's first-hit integral, to scale a neighbour's samples to a unit one.
    std::vector<double> integral(pixels, 0.0);
    for (size_t p = 0; p < pixels; ++p)
      integral[p] = firstHitIntegral(std::span<const Sample>(&samples[p * frames], frames));
    // A neighbour pools in when it shows the same surface: background excluded, normals within
    // ~8 degrees, within 2% of the view distance of this pixel's tangent plane (Reproject's
    // rules, tightened) and a similar roughness. Its samples (bounce and next-event directions)
    // are rotated into this pixel's frame; at most kPooledSamples of them, evenly strided.
    constexpr size_t kPooledSamples = 1024;
    auto dot = [](const Vec3& a, const Vec3& b) { return a.x * b.x + a.y * b.y + a.z * b.z; };
    auto neighbourSamples = [&](size_t p, std::vector<Sample>& pooled) {
      pooled.clear();
      if (spec.fitWindow <= 1 || samples[p * frames].f < 0.0f) return;
      int radius = int(spec.fitWindow / 2), px = int(p % w), py = int(p / w);
      const Vec3& n = normals[p];
      Vec3 toCamera{camera.x - positions[p].x, camera.y - positions[p].y,
                    camera.z - positions[p].z};
      double distance = std::sqrt(dot(toCamera, toCamera));
      std::vector<size_t> accepted;
      for (int y = std::max(py - radius, 0); y <= std::min(py + radius, int(h) - 1); ++y) {
        for (int x = std::max(px - radius, 0); x <= std::min(px + radius, int(w) - 1); ++x) {
          size_t q = size_t(y) * w + size_t(x);
          if (q == p || samples[q * frames].f < 0.0f || !(integral[q] > 0.0)) continue;
          Vec3 d{positions[q].x - positions[p].x, positions[q].y - positions[p].y,
                 positions[q].z - positions[p].z};
          if (dot(n, normals[q]) < 0.99 || std::abs(dot(n, d)) > 0.02 * distance ||
              std::abs(roughness[p] - roughness[q]) > 0.1f)
            continue;
          accepted.push_back(q);
        }
      }
      if (accepted.empty()) return;
      Vec3 t, b;
      orthonormalBasis(n, t, b);
      // A direction of q's square in p's; false below p's hemisphere.
      auto rotate = [&](size_t q, float& u, float& v) {
        Vec3 tq, bq;
        orthonormalBasis(normals[q], tq, bq);
        const Vec3& nq = normals[q];
        Vec3 l = squareToHemisphere(u, v);
        Vec3 world{l.x * tq.x + l.y * bq.x + l.z * nq.x, l.x * tq.y + l.y * bq.y + l.z * nq.y,
                   l.x * tq.z + l.y * bq.z + l.z * nq.z};
        Vec3 local{dot(world, t), dot(world, b), dot(world, n)};
        if (!(local.z > 0.0)) return false;
        double su, sv;
        hemisphereToSquare(local, su, sv);
        u = float(su);
        v = float(sv);
        return true;
      };
      size_t total = accepted.size() * frames, keep = std::min(total, kPooledSamples);
      for (size_t i = 0; i < keep; ++i) {
        size_t k = i * total / keep;
        size_t q = accepted[k / frames];
        Sample s = samples[q * frames + k % frames];
        if (!rotate(q, s.u, s.v)) continue;  // not a direction this pixel can sample
        if (s.g > 0.0f && !rotate(q, s.nu, s.nv)) s.g = 0.0f;
        float scale = float(1.0 / integral[q]);
        s.f *= scale;
        s.e *= scale;
        s.g *= scale;
        pooled.push_back(s);
      }
    };
    auto work = [&] {
      std::vector<Sample> pooled;
      for (size_t begin; (begin = next.fetch_add(16)) < pixels;) {
        for (size_t p = begin; p < std::min(begin + 16, pixels); ++p) {
          neighbourSamples(p, pooled);
          results[p] = evaluatePixel(std::span<const Sample>(&samples[p * frames], frames),
                                     std::span<const Model>(online[p]),
                                     spec.fitWindow > 1 ? &pooled : nullptr);
        }
      }
    };
    std::vector<std::thread> threads;
    unsigned count = std::max(1u, std::thread::hardware_concurrency());
    for (unsigned t = 0; t < count; ++t) threads.emplace_back(work);
    for (std::thread& t : threads) t.join();
    double fitSeconds = seconds(fitStart);

    size_t surface = 0, scored = 0;
    for (size_t p = 0; p < pixels; ++p) {
      bool background = samples[p * frames].f < 0.0f;
      surface += !background;
      smooth += !background && roughness[p] < minRoughness;
      scored += results[p].valid;
    }
    std::vector<Aggregate> all = aggregate(results), allFit = aggregate(results, {}, true);
    std::vector<Aggregate> crop, cropFit;
    if (!cropMask.empty()) {
      crop = aggregate(results, cropMask);
      cropFit = aggregate(results, cropMask, true);
    }
    for (auto* a : {&all, &allFit, &crop, &cropFit}) a->resize(modelNames.size());

    md << "\n## " << sceneName << "\n\n"
       << scored << " of " << surface << " surface pixels scored (at least " << kMinNonZero
       << " non-zero samples and I > 0); " << smooth << " are smoother than roughness "
       << minRoughness << ", where the trace samples the BRDF only (the fitted models are scored "
       << "there too). Probe " << number(probeSeconds, "%.1f") << " s, training "
       << number(trainSeconds, "%.1f") << " s, fitting " << number(fitSeconds, "%.1f") << " s.";
    for (size_t c = 0; c < spec.configs.size(); ++c) {
      md << " Online " << spec.configs[c].name << ": lobes in use at " << onlineInfo[c].used
         << " pixels, median total pi " << number(onlineInfo[c].medianPi) << ".";
    }
    bool hasCrop = !cropMask.empty();
    md << "\n\n| model | brdf/model | median per pixel | on its fit half |"
       << (hasCrop ? " crop brdf/model | crop median |" : "") << " of the " << ceilingName
       << " ceiling (of its fit-half value) | over " << ceilingName << "'s ratio |"
       << (hasCrop ? " crop: of the ceiling |" : "") << "\n|---|---|---|---|"
       << (hasCrop ? "---|---|" : "") << "---|---|" << (hasCrop ? "---|" : "") << "\n";
    summary << "bench-ceiling: " << sceneName << ":";
    auto quotient = [](const Aggregate& a, const Aggregate& ceilingA) -> std::optional<double> {
      if (a.ratio && ceilingA.ratio && *ceilingA.ratio > 0) return *a.ratio / *ceilingA.ratio;
      return std::nullopt;
    };
    for (size_t m = 0; m < modelNames.size(); ++m) {
      bool isOnline = m >= fittedModels, fitted = m > 0 && !isOnline;
      std::optional<double> fraction = ceilingFraction(all[m].ratio, all[lobe1Var].ratio);
      std::optional<double> fractionFit = ceilingFraction(all[m].ratio, allFit[lobe1Var].ratio);
      md << "| " << modelNames[m] << " | " << number(all[m].ratio) << " | "
         << number(all[m].medianRatio) << " | " << (fitted ? number(allFit[m].ratio) : "") << " |";
      if (hasCrop)
        md << " " << number(crop[m].ratio) << " | " << number(crop[m].medianRatio) << " |";
      md << " " << (isOnline ? number(fraction) + " (" + number(fractionFit) + ")" : "") << " | "
         << (isOnline ? number(quotient(all[m], all[lobe1Var])) : "") << " |";
      if (hasCrop)
        md << " " << (isOnline ? number(ceilingFraction(crop[m].ratio, crop[lobe1Var].ratio)) : "")
           << " |";
      md << "\n";
      for (int region = 0; region < (hasCrop ? 2 : 1); ++region) {
        const std::vector<Aggregate>& held = region ? crop : all;
        const std::vector<Aggregate>& fit = region ? cropFit : allFit;
        csv << sceneName << "," << modelNames[m] << "," << (region ? "crop" : "image") << ","
            << held[m].pixels << "," << csvNumber(held[m].ratio) << ","
            << csvNumber(held[m].medianRatio) << "," << csvNumber(fit[m].ratio) << ","
            << csvNumber(ceilingFraction(held[m].ratio, held[lobe1Var].ratio)) << ","
            << csvNumber(ceilingFraction(held[m].ratio, fit[lobe1Var].ratio)) << ","
            << csvNumber(quotient(held[m], held[lobe1Var])) << "\n";
      }
      if (m > 0) {
        summary << " " << modelNames[m] << " " << number(all[m].ratio);
        if (isOnline) summary << " (" << number(fraction) << " of " << ceilingName << ")";
      }
    }
    summary << "\n";
    std::fprintf(stderr,
                 "bench-ceiling: %s: %zu pixels scored, probe %.1f s, training %.1f s, fitting "
                 "%.1f s\n",
                 sceneName.c_str(), scored, probeSeconds, trainSeconds, fitSeconds);
  }

  md << "\n## How to read it\n\n"
     << "Each number is a variance ratio of the pixel's estimator given its first hit (the "
        "next-event sample there plus the first bounce, each MIS-weighted against the other "
        "as the trace weighs them under the density in question; later bounces as they are): "
        "the BRDF's over the model's, above 1 when the model has less variance. The probe "
        "samples the first bounce uniformly over the equal-area square (q = 1/(2 pi)) and "
        "records the bounce's integrand in two parts (what no first-bounce MIS weight touches, "
        "and the first segment's emission with its light pdf) and the next-event sample, so "
        "for a density p the bounce's integrand f_p and next-event value are reweighted and "
        "V(p) = E_q[f_p^2 / (p q)] - (E_q[f_p / q])^2 + Var(next event). `brdf/model` sums "
        "V / (I^2 + 0.01) over the scored pixels for the BRDF and for the model and divides, as "
        "relMSE weighs pixels (I: the first hit's integral, the pixel without the emission the "
        "camera sees directly), so it is comparable to bench-quality's relMSE ratio of 1-spp "
        "frames; `median per pixel` is the median of the per-pixel ratios.\n\n"
     << "The fitted models are ceilings: each is fitted on one half of a pixel's samples and "
        "scored on the other (held out), so a model that only memorises its half scores badly; "
        "the held-out ratio is what the model reaches when fitted to that many uniform samples "
        "and is pessimistic where they are few for the integrand (a small bright region seen by "
        "a handful of samples). `on its fit half` scores each fit on its own half, which is "
        "optimistic; for lobe1-var, which minimises the fit half's second moment, the two "
        "bracket what one Gaussian could reach with unlimited samples (in expectation). The "
        "pooled fits (`/NxN`) add the samples of the neighbours in an NxN window that show the "
        "same surface (normals within 8 degrees, within 2% of the view distance of the tangent "
        "plane, roughness within 0.1), rotated into the pixel's frame and each neighbour scaled "
        "to a unit mean, as the online training pools its 5x5 window's VPLs; they are still "
        "scored on the pixel's own held-out half, and are the tighter ceiling where the "
        "integrand varies slowly across the surface. `lobe1-em` is the paper's model (one "
        "Gaussian beside the BRDF) fitted by weighted-likelihood EM to convergence on the "
        "integrand with its emission unweighted (the paper's Li), what the paper's online EM "
        "tends to, aiming at lights next-event estimation already finds; `lobe1-var` is the "
        "same model chosen for the lowest V (EM on both the unweighted and the BRDF-weighted "
        "integrand, chi-square EM, pi and the lobe's size searched); `lobe2-em` and `lobe4-em` "
        "tell what more lobes would add; `hist8` (an 8x8 piecewise-constant density mixed 0.9 : "
        "0.1 with the BRDF) is "
        "a non-parametric reference whose 64 cells need many samples. `online:<config>` is the Γ "
        "the configuration trained in its frames, used as the trace uses it (every lobe trained "
        "an epoch, roughness at least guidingMinRoughness, else the BRDF), scored on all "
        "samples.\n\n"
     << "`of the " << ceilingName << " ceiling` = (1 - 1/r_online) / (1 - 1/r_ceiling): the share "
     << "of the variance one Gaussian could remove that the online training removes (1: all of "
        "it; above 1: the online lobes beat the fitted ones; negative: they add variance; — "
        "where the ceiling removes nothing), in parentheses against the ceiling's fit-half "
        "ratio (the optimistic ceiling); `over "
     << ceilingName
     << "'s ratio` is r_online / r_ceiling. The online Γ is scored as the trace uses it, "
        "so its BRDF-only pixels count as ratio 1. Far below 1 with a high ceiling means the "
        "training is the gap; a ceiling near 1 with higher lobe2/lobe4/hist ratios means the "
        "model is.\n";

  const std::filesystem::path mdFile = out / (spec.name + ".md");
  const std::filesystem::path csvFile = out / (spec.name + ".csv");
  writeFileAtomically(mdFile, md.str());
  writeFileAtomically(csvFile, csv.str());
  std::fputs(summary.str().c_str(), stdout);
  std::fprintf(stdout, "bench-ceiling: wrote %s and %s in %.0f s\n", mdFile.string().c_str(),
               csvFile.string().c_str(), seconds(started));
  return reportValidation(device);
}

}  // namespace guidegraph::cli
