#include "guidegraph/params.h"

#include <algorithm>
#include <cmath>
#include <iomanip>
#include <sstream>

#include "guidegraph/error.h"

namespace guidegraph {

std::string_view paramTypeName(ParamType type) {
  switch (type) {
    case ParamType::Bool:
      return "bool";
    case ParamType::Int:
      return "int";
    case ParamType::Float:
      return "float";
    case ParamType::Choice:
      return "choice";
    case ParamType::Path:
      return "path";
  }
  return "?";
}

namespace {

std::string number(double v) {
  std::ostringstream s;
  s << std::setprecision(12) << v;  // 1073741824, not 1.07374e+09
  return s.str();
}

std::string joinChoices(const std::vector<std::string>& choices) {
  std::string out;
  for (const auto& c : choices) out += (out.empty() ? "\"" : ", \"") + c + "\"";
  return out;
}

}  // namespace

ParamDesc& ParamSchema::addBool(std::string name, bool defaultValue, std::string doc) {
  params_.push_back({std::move(name), ParamType::Bool, defaultValue, {}, {}, {}, std::move(doc)});
  return params_.back();
}

ParamDesc& ParamSchema::addInt(std::string name, int defaultValue, int min, int max,
                               std::string doc) {
  params_.push_back({std::move(name),
                     ParamType::Int,
                     defaultValue,
                     double(min),
                     double(max),
                     {},
                     std::move(doc)});
  return params_.back();
}

ParamDesc& ParamSchema::addFloat(std::string name, double defaultValue, double min, double max,
                                 std::string doc) {
  params_.push_back(
      {std::move(name), ParamType::Float, defaultValue, min, max, {}, std::move(doc)});
  return params_.back();
}

ParamDesc& ParamSchema::addChoice(std::string name, std::string defaultValue,
                                  std::vector<std::string> choices, std::string doc) {
  params_.push_back({std::move(name),
                     ParamType::Choice,
                     std::move(defaultValue),
                     {},
                     {},
                     std::move(choices),
                     std::move(doc)});
  return params_.back();
}

ParamDesc& ParamSchema::addPath(std::string name, std::string defaultValue, std::string doc) {
  params_.push_back(
      {std::move(name), ParamType::Path, std::move(defaultValue), {}, {}, {}, std::move(doc)});
  return params_.back();
}

const ParamDesc* ParamSchema::find(const std::string& name) const {
  for (const auto& p : params_) {
    if (p.name == name) return &p;
  }
  return nullptr;
}

std::string ParamSchema::check(const std::string& name, const Json& value) const {
  const ParamDesc* p = find(name);
  if (!p) {
    std::string known;
    for (const auto& d : params_) known += (known.empty() ? "" : ", ") + d.name;
    return "unknown parameter (expected one of: " + (known.empty() ? "none" : known) + ")";
  }
  std::string got = value.dump();
  switch (p->type) {
    case ParamType::Bool:
      if (!value.is_boolean()) return "expected true or false, got " + got;
      return "";
    case ParamType::Int: {
      bool integral =
          value.is_number_integer() ||
          (value.is_number_float() && std::floor(value.get<double>()) == value.get<double>());
      if (!integral)
        return "expected an integer in [" + number(*p->min) + ", " + number(*p->max) + "], got " +
               got;
      double v = value.get<double>();
      if (v < *p->min || v > *p->max) {
        return "expected an integer in [" + number(*p->min) + ", " + number(*p->max) + "], got " +
               got;
      }
      return "";
    }
    case ParamType::Float: {
      if (!value.is_number())
        return "expected a number in [" + number(*p->min) + ", " + number(*p->max) + "], got " +
               got;
      double v = value.get<double>();
      if (!std::isfinite(v) || v < *p->min || v > *p->max) {
        return "expected a number in [" + number(*p->min) + ", " + number(*p->max) + "], got " +
               got;
      }
      return "";
    }
    case ParamType::Choice:
      if (!value.is_string()) return "expected one of " + joinChoices(p->choices) + ", got " + got;
      for (const auto& c : p->choices) {
        if (c == value.get<std::string>()) return "";
      }
      return "expected one of " + joinChoices(p->choices) + ", got " + got;
    case ParamType::Path: {
      if (!value.is_string()) return "expected a file path (a string), got " + got;
      const std::string& path = value.get_ref<const std::string&>();
      // Bounded so a graph file cannot make the runtime build huge strings; NUL would cut the
      // name short in every system call.
      if (path.size() > kMaxPathParamBytes)
        return "expected a file path of at most " + std::to_string(kMaxPathParamBytes) +
               " bytes, got " + std::to_string(path.size()) + " bytes";
      if (path.find('\0') != std::string::npos) return "a file path cannot contain a NUL character";
      return "";
    }
  }
  return "";
}

Json ParamSchema::parseText(const std::string& name, const std::string& text) const {
  const ParamDesc* p = find(name);
  if (!p || p->type == ParamType::Choice || p->type == ParamType::Path) return text;
  if (p->type == ParamType::Bool) {
    if (text == "true" || text == "1" || text == "on") return true;
    if (text == "false" || text == "0" || text == "off") return false;
    return text;  // check() reports it
  }
  try {
    size_t used = 0;
    double v = std::stod(text, &used);
    if (used != text.size()) return text;
    // "nan" and "inf" stay text, so check() quotes them rather than JSON's null.
    if (!std::isfinite(v)) return text;
    // Only integers that int64 holds exactly become ints; 1e30 stays a double for check().
    if (p->type == ParamType::Int && std::floor(v) == v && std::fabs(v) <= 9007199254740992.0)
      return int64_t(v);
    return v;
  } catch (const std::exception&) {
    return text;
  }
}

const Json& Params::get(const std::string& name) const {
  auto it = values_.find(name);
  if (it == values_.end()) throw Error("parameter '" + name + "' is not declared by this pass");
  return *it;
}

bool Params::getBool(const std::string& name) const {
  return get(name).get<bool>();
}
int Params::getInt(const std::string& name) const {
  return int(get(name).get<double>());
}
float Params::getFloat(const std::string& name) const {
  return get(name).get<float>();
}
std::string Params::getString(const std::string& name) const {
  return get(name).get<std::string>();
}

Json ParamSchema::accept(const std::string& name, const Json& value,
                         const std::string& where) const {
  std::string problem = check(name, value);
  if (!problem.empty()) throw Error(where + (where.empty() ? "" : ".") + name + ": " + problem);
  return find(name)->type == ParamType::Int ? Json(int64_t(value.get<double>())) : value;
}

uint32_t Params::getChoiceIndex(const std::string& name) const {
  const ParamDesc* d = schema_ ? schema_->find(name) : nullptr;
  if (!d || d->type != ParamType::Choice) throw Error(name + ": not a choice parameter");
  std::string value = getString(name);
  auto it = std::find(d->choices.begin(), d->choices.end(), value);
  if (it == d->choices.end()) throw Error(name + ": \"" + value + "\" is not one of its choices");
  return uint32_t(it - d->choices.begin());
}

void Params::set(const std::string& name, Json value) {
  values_[name] = schema_ ? schema_->accept(name, value, "") : std::move(value);
}

}  // namespace guidegraph
