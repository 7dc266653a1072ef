// Parsing of bench-quality's spec (quality_spec.h).
#include "quality_spec.h"

#include <algorithm>
#include <fstream>

#include "commands.h"
#include "guidegraph/error.h"
#include "guidegraph/params.h"

namespace guidegraph::cli {
namespace {

template <typename T>
T field(const Json& j, const std::string& file, const std::string& key, T fallback) {
  if (!j.contains(key)) return fallback;
  try {
    return j[key].get<T>();
  } catch (const std::exception&) {
    throw Error(file + ": " + key + ": wrong type (expected " +
                (std::is_same_v<T, std::string> ? "a string" : "a number") + ")");
  }
}

}  // namespace

Spec loadSpec(const std::filesystem::path& file) {
  std::ifstream in(file);
  if (!in) throw Error(file.string() + ": cannot open bench spec");
  Json j;
  try {
    j = Json::parse(in);
  } catch (const Json::parse_error& e) {
    throw Error(file.string() + ": " + e.what());
  }
  std::string f = file.string();
  Spec s;
  s.name = field<std::string>(j, f, "name", file.stem().string());
  s.description = field<std::string>(j, f, "description", "");
  if (j.contains("size")) {
    if (!j["size"].is_array() || j["size"].size() != 2)
      throw Error(f + ": size: expected [width, height]");
    s.width = j["size"][0].get<uint32_t>();
    s.height = j["size"][1].get<uint32_t>();
  }
  s.referenceSpp = field<uint32_t>(j, f, "referenceSpp", s.referenceSpp);
  if (j.contains("referenceSppByScene")) {
    const Json& by = j["referenceSppByScene"];
    if (!by.is_object()) throw Error(f + ": referenceSppByScene: expected {\"scene\": spp, ...}");
    for (const auto& [scene, spp] : by.items()) {
      if (!spp.is_number_unsigned() || spp.get<uint64_t>() == 0 || spp.get<uint64_t>() > 1u << 20)
        throw Error(f + ": referenceSppByScene." + scene +
                    ": expected a whole number of samples in [1, 1048576]");
      s.referenceSppByScene[scene] = spp.get<uint32_t>();
    }
  }
  s.warmup = field<uint32_t>(j, f, "warmup", s.warmup);
  s.frames = std::max(1u, field<uint32_t>(j, f, "frames", s.frames));
  s.movingFrames = field<uint32_t>(j, f, "movingFrames", s.movingFrames);
  s.trainFrames = field<uint32_t>(j, f, "trainFrames", s.trainFrames);
  s.costFrames = std::max(1u, field<uint32_t>(j, f, "costFrames", s.costFrames));
  s.cropScale = std::max(1u, field<uint32_t>(j, f, "cropScale", s.cropScale));
  if (j.contains("autoCrop")) {
    const Json& c = j["autoCrop"];
    if (!c.is_array() || c.size() != 2 || !c[0].is_number_unsigned() || !c[1].is_number_unsigned())
      throw Error(f + ": autoCrop: expected [width, height]");
    s.autoCropWidth = c[0].get<uint32_t>();
    s.autoCropHeight = c[1].get<uint32_t>();
    if (!s.autoCropWidth || !s.autoCropHeight || s.autoCropWidth > s.width ||
        s.autoCropHeight > s.height || j.contains("crop"))
      throw Error(f + ": autoCrop: expected a size inside the bench size, and no crop beside it");
  }
  if (j.contains("crop")) {
    const Json& c = j["crop"];
    if (!c.is_array() || c.size() != 4) throw Error(f + ": crop: expected [x, y, width, height]");
    for (const auto& v : c) s.crop.push_back(v.get<uint32_t>());
    if (s.crop[2] == 0 || s.crop[3] == 0 || s.crop[0] + s.crop[2] > s.width ||
        s.crop[1] + s.crop[3] > s.height)
      throw Error(f + ": crop: the box must lie inside the bench size");
  }
  for (const char* key : {"costSizes", "costConfigs"}) {
    if (!j.contains(key)) continue;
    if (!j[key].is_array()) throw Error(f + ": " + key + ": expected an array of strings");
    for (const auto& v : j[key]) {
      if (!v.is_string()) throw Error(f + ": " + key + ": expected an array of strings");
      (std::string(key) == "costSizes" ? s.costSizes : s.costConfigs)
          .push_back(v.get<std::string>());
    }
  }
  if (j.contains("referenceParams")) {
    if (!j["referenceParams"].is_array())
      throw Error(f + ": referenceParams: expected an array of \"pass.name=value\" strings");
    for (const auto& p : j["referenceParams"]) {
      if (!p.is_string())
        throw Error(f + ": referenceParams: expected an array of \"pass.name=value\" strings");
      s.referenceParams.push_back(p.get<std::string>());
    }
  }
  s.fps = field<float>(j, f, "fps", s.fps);
  if (!j.contains("scenes") || !j["scenes"].is_array())
    throw Error(f + ": scenes: expected an array of scene names");
  for (const auto& name : j["scenes"]) s.scenes.push_back(name.get<std::string>());
  if (!j.contains("configs") || !j["configs"].is_array() || j["configs"].empty()) {
    throw Error(f + ": configs: expected a non-empty array");
  }
  for (size_t i = 0; i < j["configs"].size(); ++i) {
    const Json& c = j["configs"][i];
    std::string path = f + ": configs[" + std::to_string(i) + "]";
    Config config;
    config.name = field<std::string>(c, path, "name", "config" + std::to_string(i));
    config.graph = field<std::string>(c, path, "graph", "pt.json");
    config.output = field<std::string>(c, path, "output", "trace.color");
    if (c.contains("params")) {
      for (const auto& p : c["params"]) config.params.push_back(p.get<std::string>());
    }
    config.baseline = field<std::string>(c, path, "baseline", "");
    s.configs.push_back(config);
  }
  for (size_t i = 0; i < s.configs.size(); ++i) {
    Config& config = s.configs[i];
    if (config.baseline.empty()) config.baseline = s.configs.front().name;
    if (!findConfig(s, config.baseline))
      throw Error(f + ": configs[" + std::to_string(i) + "].baseline: no configuration named '" +
                  config.baseline + "'");
  }
  s.seeds = field<uint32_t>(j, f, "seeds", s.seeds);
  if (s.seeds < 1 || s.seeds > 64) throw Error(f + ": seeds: expected a whole number in [1, 64]");
  if (j.contains("lightChange")) {
    const Json& c = j["lightChange"];
    if (!c.is_object() || !c.contains("scene") || !c.contains("to"))
      throw Error(f + ": lightChange: expected {\"scene\": name, \"to\": name, \"frames\": n}");
    LightChange l;
    l.scene = field<std::string>(c, f + ": lightChange", "scene", "");
    l.to = field<std::string>(c, f + ": lightChange", "to", "");
    l.frames = field<uint32_t>(c, f + ": lightChange", "frames", l.frames);
    l.settledFrames = field<uint32_t>(c, f + ": lightChange", "settledFrames", l.settledFrames);
    l.runs = field<uint32_t>(c, f + ": lightChange", "runs", l.runs);
    if (l.frames < 4 || l.settledFrames < 1 || l.runs < 1 || l.runs > 64)
      throw Error(f +
                  ": lightChange: frames must be at least 4, settledFrames at least 1 and "
                  "runs within 1..64");
    s.lightChange = l;
  }
  for (const std::string& name : s.costConfigs) {
    bool known = false;
    for (const Config& c : s.configs) known = known || c.name == name;
    if (!known) throw Error(f + ": costConfigs: no configuration named '" + name + "'");
  }
  for (const std::string& size : s.costSizes) {
    parseSize(size, f + ": costSizes");
  }
  return s;
}

const Config* findConfig(const Spec& spec, const std::string& name) {
  for (const Config& c : spec.configs)
    if (c.name == name) return &c;
  return nullptr;
}

}  // namespace guidegraph::cli
