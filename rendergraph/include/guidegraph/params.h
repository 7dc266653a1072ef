// Pass parameters are declared once (name, type, default, range, one-line doc); the schema
// validates graph JSON and command-line overrides and generates the pass reference.
#pragma once

#include <cstdint>
#include <nlohmann/json.hpp>
#include <optional>
#include <string>
#include <vector>

namespace guidegraph {

using Json = nlohmann::ordered_json;

// Path: a file name, stored and validated as a string (at most kMaxPathParamBytes bytes, no
// NUL). A relative path given in a graph file (or set on its GraphDesc before the graph is
// built) is relative to the graph file's folder; Graph::setParam takes it relative to the
// working directory. An empty path means "none".
enum class ParamType { Bool, Int, Float, Choice, Path };

inline constexpr size_t kMaxPathParamBytes = 4096;

struct ParamDesc {
  std::string name;
  ParamType type = ParamType::Float;
  Json defaultValue;
  std::optional<double> min;
  std::optional<double> max;
  std::vector<std::string> choices;  // for Choice
  std::string doc;
  // A change recompiles the pass (the value becomes a shader define), rather than being read
  // per frame.
  bool recompiles = false;
};

std::string_view paramTypeName(ParamType type);

class ParamSchema {
 public:
  ParamDesc& addBool(std::string name, bool defaultValue, std::string doc);
  ParamDesc& addInt(std::string name, int defaultValue, int min, int max, std::string doc);
  ParamDesc& addFloat(std::string name, double defaultValue, double min, double max,
                      std::string doc);
  ParamDesc& addChoice(std::string name, std::string defaultValue, std::vector<std::string> choices,
                       std::string doc);
  ParamDesc& addPath(std::string name, std::string defaultValue, std::string doc);

  const std::vector<ParamDesc>& params() const { return params_; }
  const ParamDesc* find(const std::string& name) const;

  // Checks `value` against the declaration of `name`; returns "" when it is valid, otherwise
  // what was expected (e.g. "expected an integer in [0, 64], got 100").
  std::string check(const std::string& name, const Json& value) const;
  // `value` as a pass keeps it, the one gate every way in passes through (graph file, command
  // line, Graph::setParam, Params::set): checked, or Error("<where>.<name>: <what was
  // expected>"), and integers given as 4.0 kept as 4.
  Json accept(const std::string& name, const Json& value, const std::string& where) const;
  // Parses a command-line string ("true", "4", "0.5", "aces", "ref.exr") into a typed JSON
  // value.
  Json parseText(const std::string& name, const std::string& text) const;

 private:
  std::vector<ParamDesc> params_;
};

// The values a pass runs with: declared defaults overlaid with the graph's and the command
// line's values (all validated before they get here).
class Params {
 public:
  Params() = default;
  Params(const ParamSchema* schema, Json values) : schema_(schema), values_(std::move(values)) {}

  bool getBool(const std::string& name) const;
  int getInt(const std::string& name) const;
  float getFloat(const std::string& name) const;
  std::string getString(const std::string& name) const;
  // A choice's position among its schema's choices: what a shader receives for it (as a push
  // constant or a define), so the order lives in the schema alone.
  uint32_t getChoiceIndex(const std::string& name) const;
  const Json& get(const std::string& name) const;
  void set(const std::string& name, Json value);
  const Json& values() const { return values_; }
  const ParamSchema* schema() const { return schema_; }

 private:
  const ParamSchema* schema_ = nullptr;
  Json values_ = Json::object();
};

}  // namespace guidegraph
