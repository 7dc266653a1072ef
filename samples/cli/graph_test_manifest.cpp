#include "graph_test_manifest.h"

#include <fnmatch.h>

#include <cmath>
#include <fstream>
#include <set>
#include <sstream>

#include "commands.h"
#include "guidegraph/error.h"
#include "guidegraph/params.h"

namespace guidegraph::cli {
namespace {

std::string shown(const Json& value) {
  std::string text = value.dump();
  return text.size() > 60 ? text.substr(0, 57) + "..." : text;
}

// Reads fields of one object, each error naming the manifest and the field's JSON path. A case's
// field missing from it is taken from the manifest's "defaults" (its own path then).
class Fields {
 public:
  Fields(std::string file, const Json& object, std::string path, const Json* defaults = nullptr)
      : file_(std::move(file)), object_(object), path_(std::move(path)), defaults_(defaults) {}

  [[noreturn]] void fail(const std::string& field, const std::string& what) const {
    throw Error(file_ + ": " + join(field) + ": " + what);
  }
  std::string join(const std::string& field) const {
    return path_.empty() ? field : path_ + "." + field;
  }
  // The value of `field` and its path, or null when neither the object nor the defaults have it.
  std::pair<const Json*, std::string> find(const std::string& field) const {
    if (object_.contains(field)) return {&object_[field], join(field)};
    if (defaults_ && defaults_->contains(field)) return {&(*defaults_)[field], "defaults." + field};
    return {nullptr, join(field)};
  }
  void only(const std::set<std::string>& known) const {
    for (const auto& [key, value] : object_.items()) {
      if (!known.count(key)) {
        std::string list;
        for (const std::string& k : known) list += (list.empty() ? "" : ", ") + k;
        fail(key, "unknown field (expected one of " + list + ")");
      }
    }
  }
  std::string text(const std::string& field, const std::string& fallback, bool required = false) {
    auto [value, where] = find(field);
    if (!value) {
      if (required) throw Error(file_ + ": " + where + ": expected a string, got nothing");
      return fallback;
    }
    if (!value->is_string() || value->get<std::string>().empty())
      throw Error(file_ + ": " + where + ": expected a non-empty string, got " + shown(*value));
    return value->get<std::string>();
  }
  uint32_t count(const std::string& field, uint32_t fallback, uint32_t min, uint32_t max) {
    auto [value, where] = find(field);
    if (!value) return fallback;
    bool whole = value->is_number_integer() ||
                 (value->is_number_float() && std::floor(value->get<double>()) == *value);
    if (!whole || value->get<double>() < min || value->get<double>() > max)
      throw Error(file_ + ": " + where + ": expected an integer in [" + std::to_string(min) + ", " +
                  std::to_string(max) + "], got " + shown(*value));
    return uint32_t(value->get<double>());
  }
  double number(const std::string& field, double fallback, double min, double max,
                bool openMin = false) {
    auto [value, where] = find(field);
    if (!value) return fallback;
    double v = value->is_number() ? value->get<double>() : NAN;
    if (!value->is_number() || !std::isfinite(v) || v < min || (openMin && v == min) || v > max) {
      std::ostringstream range;
      range << (openMin ? "(" : "[") << min << ", " << max << "]";
      throw Error(file_ + ": " + where + ": expected a number in " + range.str() + ", got " +
                  shown(*value));
    }
    return v;
  }
  bool flag(const std::string& field, bool fallback) {
    auto [value, where] = find(field);
    if (!value) return fallback;
    if (!value->is_boolean())
      throw Error(file_ + ": " + where + ": expected true or false, got " + shown(*value));
    return value->get<bool>();
  }

 private:
  std::string file_;
  const Json& object_;
  std::string path_;
  const Json* defaults_;
};

const std::set<std::string> kCaseDefaults = {
    "size",  "frames", "seeds",   "seed_base", "golden_seeds",   "golden_seed_base",
    "alpha", "block",  "animate", "fps",       "average_frames", "deterministic_seed",
    "scene"};

CheckSpec parseCheck(const std::string& file, const Json& json, const std::string& where,
                     const Json* defaults, const Json& caseJson) {
  CheckSpec check;
  check.where = where;
  if (!json.is_object())
    throw Error(file + ": " + where + ": expected an object, got " + shown(json));
  Fields f(file, json, where);
  f.only({"output", "mode", "metric", "bound", "block", "alpha", "max_variance_ratio"});
  check.output = f.text("output", "", true);
  size_t dot = check.output.find('.');
  if (dot == std::string::npos || dot == 0 || dot + 1 == check.output.size())
    f.fail("output", "expected \"pass.port\", got \"" + check.output + "\"");
  std::string mode = f.text("mode", "", true);
  if (mode == "exact") {
    check.mode = CheckMode::Exact;
  } else if (mode == "tolerance") {
    check.mode = CheckMode::Tolerance;
  } else if (mode == "statistical") {
    check.mode = CheckMode::Statistical;
  } else {
    f.fail("mode", "expected exact, tolerance or statistical, got \"" + mode + "\"");
  }
  auto refuse = [&](const char* field, const char* modes) {
    if (json.contains(field)) f.fail(field, std::string("only for mode ") + modes);
  };
  if (check.mode == CheckMode::Tolerance) {
    check.metric = f.text("metric", "", true);
    if (check.metric != "max_abs" && check.metric != "mean_abs" && check.metric != "rmse" &&
        check.metric != "relmse")
      f.fail("metric", "expected max_abs, mean_abs, rmse or relmse, got \"" + check.metric + "\"");
    if (!json.contains("bound")) f.fail("bound", "expected a number >= 0, got nothing");
    check.bound = f.number("bound", 0, 0, 1e30);
  } else {
    refuse("metric", "tolerance");
    refuse("bound", "tolerance");
  }
  if (check.mode == CheckMode::Statistical) {
    // The case's (and the defaults') block and alpha, unless the check sets its own.
    Fields inherited(file, caseJson, where.substr(0, where.rfind(".checks")), defaults);
    check.block =
        json.contains("block") ? f.count("block", 8, 1, 256) : inherited.count("block", 8, 1, 256);
    check.alpha = json.contains("alpha") ? f.number("alpha", 0.001, 0, 0.5, true)
                                         : inherited.number("alpha", 0.001, 0, 0.5, true);
    check.maxVarianceRatio = f.number("max_variance_ratio", 0, 1, 1e6);
  } else {
    refuse("block", "statistical");
    refuse("alpha", "statistical");
    refuse("max_variance_ratio", "statistical");
  }
  return check;
}

CaseSpec parseCase(const std::string& file, const std::filesystem::path& folder, const Json& json,
                   const std::string& where, const Json* defaults) {
  CaseSpec c;
  c.where = where;
  if (!json.is_object())
    throw Error(file + ": " + where + ": expected an object, got " + shown(json));
  Fields f(file, json, where, defaults);
  std::set<std::string> known = kCaseDefaults;
  known.insert({"name", "graph", "params", "checks", "description"});
  f.only(known);
  c.name = f.text("name", "", true);
  for (char ch : c.name) {
    if (!std::isalnum(static_cast<unsigned char>(ch)) && ch != '-' && ch != '_' && ch != '.')
      f.fail("name", "expected letters, digits, '-', '_' and '.' only, got \"" + c.name + "\"");
  }
  c.graphText = f.text("graph", "", true);
  c.graph = (folder / c.graphText).lexically_normal();
  if (!std::filesystem::is_regular_file(c.graph))
    f.fail("graph", "expected a graph file, got \"" + c.graphText + "\" (" + c.graph.string() +
                        " does not exist)");
  c.sceneText = f.text("scene", "");
  if (!c.sceneText.empty()) {
    c.scene = (folder / c.sceneText).lexically_normal();
    if (!std::filesystem::is_regular_file(c.scene))
      throw Error(file + ": " + f.find("scene").second + ": expected a scene file, got \"" +
                  c.sceneText + "\" (" + c.scene.string() + " does not exist)");
  }
  std::string size = f.text("size", "48x27");
  auto [w, h] = parseSize(size, file + ": " + f.find("size").second);
  c.width = w;
  c.height = h;
  c.frames = f.count("frames", 4, 1, 100000);
  c.seeds = f.count("seeds", 16, 4, 100000);
  c.seedBase = f.count("seed_base", 0, 0, 0x7fffffff);
  c.goldenSeeds = f.count("golden_seeds", 2 * c.seeds, 4, 100000);
  c.goldenSeedBase = f.count("golden_seed_base", 1000000, 0, 0x7fffffff);
  c.deterministicSeed = f.count("deterministic_seed", 0, 0, 0x7fffffff);
  c.averageFrames = f.count("average_frames", 1, 1, c.frames);
  c.animate = f.flag("animate", false);
  c.fps = f.number("fps", 30.0, 0, 1e6, true);
  if (c.animate && c.scene.empty()) f.fail("animate", "needs a scene (its camera path)");
  if (json.contains("params")) {
    const Json& params = json["params"];
    if (!params.is_array())
      f.fail("params", "expected an array of \"pass.name=value\", got " + shown(params));
    for (size_t i = 0; i < params.size(); ++i) {
      const Json& p = params[i];
      std::string text = p.is_string() ? p.get<std::string>() : "";
      size_t dot = text.find('.'), eq = text.find('=');
      if (dot == std::string::npos || eq == std::string::npos || dot == 0 || dot > eq ||
          eq == dot + 1)
        f.fail("params[" + std::to_string(i) + "]",
               "expected \"pass.name=value\", got " + shown(p));
      c.params.push_back(text);
    }
  }
  if (!json.contains("checks")) f.fail("checks", "expected an array of checks, got nothing");
  const Json& checks = json["checks"];
  if (!checks.is_array() || checks.empty())
    f.fail("checks", "expected a non-empty array of checks, got " + shown(checks));
  std::set<std::string> outputs;
  for (size_t i = 0; i < checks.size(); ++i) {
    std::string path = where + ".checks[" + std::to_string(i) + "]";
    c.checks.push_back(parseCheck(file, checks[i], path, defaults, json));
    if (!outputs.insert(c.checks.back().output).second)
      throw Error(file + ": " + path + ".output: \"" + c.checks.back().output +
                  "\" is checked twice in this case");
  }
  return c;
}

}  // namespace

bool CaseSpec::hasStatistical() const {
  for (const CheckSpec& c : checks)
    if (c.mode == CheckMode::Statistical) return true;
  return false;
}

bool CaseSpec::hasDeterministic() const {
  for (const CheckSpec& c : checks)
    if (c.mode != CheckMode::Statistical) return true;
  return false;
}

const char* modeName(CheckMode mode) {
  switch (mode) {
    case CheckMode::Exact:
      return "exact";
    case CheckMode::Tolerance:
      return "tolerance";
    case CheckMode::Statistical:
      return "statistical";
  }
  return "?";
}

Manifest loadManifest(const std::filesystem::path& path) {
  const std::string file = path.string();
  std::ifstream in(path, std::ios::binary);
  if (!in) throw Error(file + ": cannot read the manifest");
  std::stringstream text;
  text << in.rdbuf();
  Json json;
  try {
    json = Json::parse(text.str());
  } catch (const std::exception& e) {
    throw Error(file + ": not valid JSON: " + e.what());
  }
  if (!json.is_object()) throw Error(file + ": expected a JSON object, got " + shown(json));
  Fields top(file, json, "");
  top.only({"$schema", "description", "goldens", "defaults", "cases"});
  Manifest m;
  m.file = std::filesystem::absolute(path).lexically_normal();
  std::filesystem::path folder = m.file.parent_path();
  m.goldens = (folder / top.text("goldens", "goldens")).lexically_normal();
  const Json* defaults = nullptr;
  if (json.contains("defaults")) {
    defaults = &json["defaults"];
    if (!defaults->is_object()) top.fail("defaults", "expected an object, got " + shown(*defaults));
    Fields(file, *defaults, "defaults").only(kCaseDefaults);
  }
  if (!json.contains("cases")) top.fail("cases", "expected an array of cases, got nothing");
  const Json& cases = json["cases"];
  if (!cases.is_array() || cases.empty())
    top.fail("cases", "expected a non-empty array of cases, got " + shown(cases));
  std::set<std::string> names;
  for (size_t i = 0; i < cases.size(); ++i) {
    std::string where = "cases[" + std::to_string(i) + "]";
    m.cases.push_back(parseCase(file, folder, cases[i], where, defaults));
    if (!names.insert(m.cases.back().name).second)
      throw Error(file + ": " + where + ".name: \"" + m.cases.back().name +
                  "\" names an earlier case too; expected a unique name");
  }
  return m;
}

bool matchesFilter(const std::string& pattern, const std::string& name) {
  return ::fnmatch(pattern.c_str(), name.c_str(), 0) == 0;
}

}  // namespace guidegraph::cli
