#include "guidegraph/registry.h"

#include <dlfcn.h>

#include <algorithm>
#include <cstdlib>
#include <iomanip>
#include <sstream>

#include "guidegraph/error.h"
#include "paths.h"

namespace guidegraph {

namespace {
constexpr const char* kEntryPoint = "guidegraphRegisterPlugin";
}

PassRegistry::PassRegistry() = default;

PassRegistry::~PassRegistry() {
  // Factories point into the libraries: drop them before unloading.
  passes_.clear();
  for (void* library : libraries_) dlclose(library);
}

void PassRegistry::addFactory(const std::string& type, const std::string& description,
                              ParamSchema schema,
                              std::function<std::unique_ptr<RenderPass>()> factory) {
  auto existing = passes_.find(type);
  if (existing != passes_.end()) {
    // The same pass seen twice (linked and as a plugin, or two plugin folders): first wins.
    return;
  }
  passes_[type] =
      PassInfo{type, description, std::move(schema), std::move(factory), loadingOrigin_};
}

void PassRegistry::loadPlugin(const std::filesystem::path& file) {
  if (!std::filesystem::exists(file)) throw Error(file.string() + ": plugin file not found");
  void* library = dlopen(file.c_str(), RTLD_NOW | RTLD_LOCAL);
  if (!library) throw Error(file.string() + ": cannot load plugin: " + dlerror());
  auto entry = reinterpret_cast<GuidegraphRegisterPluginFn>(dlsym(library, kEntryPoint));
  if (!entry) {
    dlclose(library);
    throw Error(file.string() + ": not a guidegraph plugin (no exported " + kEntryPoint + ")");
  }
  libraries_.push_back(library);
  loadingOrigin_ = file.string();
  try {
    entry(*this);
  } catch (...) {
    loadingOrigin_ = "linked";
    throw;
  }
  loadingOrigin_ = "linked";
}

size_t PassRegistry::loadPluginFolder(const std::filesystem::path& folder) {
  if (!std::filesystem::is_directory(folder)) return 0;
  std::vector<std::filesystem::path> files;
  for (const auto& entry : std::filesystem::directory_iterator(folder)) {
    if (entry.is_regular_file() && entry.path().extension() == ".so") files.push_back(entry.path());
  }
  std::sort(files.begin(), files.end());
  for (const auto& f : files) loadPlugin(f);
  return files.size();
}

std::vector<std::filesystem::path> PassRegistry::defaultPluginFolders() {
  std::vector<std::filesystem::path> folders;
  if (const char* env = std::getenv("GUIDEGRAPH_PLUGIN_PATH")) {
    std::istringstream list(env);
    std::string item;
    while (std::getline(list, item, ':')) {
      if (!item.empty()) folders.emplace_back(item);
    }
  }
  std::filesystem::path exe = executableDir();
  for (auto candidate : {exe / ".." / "plugins", exe / ".." / "lib" / "guidegraph" / "plugins"}) {
    if (std::filesystem::is_directory(candidate)) folders.push_back(candidate.lexically_normal());
  }
  // An installed tree: beside the library, wherever the host executable is.
  for (const auto& candidate : installedPluginFolders()) {
    std::error_code ec;
    bool seen = std::any_of(folders.begin(), folders.end(), [&](const auto& f) {
      return std::filesystem::equivalent(f, candidate, ec);
    });
    if (!seen) folders.push_back(candidate);
  }
  return folders;
}

void PassRegistry::loadDefaultPlugins() {
  for (const auto& folder : defaultPluginFolders()) loadPluginFolder(folder);
}

bool PassRegistry::tryLoadPluginFor(const std::string& type) {
  for (const auto& folder : defaultPluginFolders()) {
    std::filesystem::path candidate = folder / (type + ".so");
    if (std::filesystem::is_regular_file(candidate)) {
      loadPlugin(candidate);
      return find(type) != nullptr;
    }
  }
  return false;
}

const PassInfo* PassRegistry::find(const std::string& type) const {
  auto it = passes_.find(type);
  return it == passes_.end() ? nullptr : &it->second;
}

std::vector<const PassInfo*> PassRegistry::all() const {
  std::vector<const PassInfo*> out;
  for (const auto& [type, info] : passes_) out.push_back(&info);
  return out;
}

std::unique_ptr<RenderPass> PassRegistry::create(const std::string& type, const std::string& name,
                                                 const Json& params, std::string where) const {
  const PassInfo* info = find(type);
  if (!info) throw Error("unknown pass type '" + type + "'");
  Json values = Json::object();
  for (const ParamDesc& p : info->schema.params()) values[p.name] = p.defaultValue;
  if (where.empty()) where = name + ".params";
  for (const auto& [key, value] : params.items())
    values[key] = info->schema.accept(key, value, where);
  std::unique_ptr<RenderPass> pass = info->factory();
  pass->name_ = name;
  pass->type_ = type;
  pass->params_ = Params(&info->schema, std::move(values));
  return pass;
}

namespace {

std::string kindName(const PortDesc& p) {
  if (p.kind == ResourceKind::Buffer) return "buffer";
  std::string format =
      p.format == Format::Unknown ? "any format" : std::string(formatName(p.format));
  return "texture, " + format;
}

std::string rangeText(const ParamDesc& p) {
  std::ostringstream s;
  switch (p.type) {
    case ParamType::Bool:
      return "true / false";
    case ParamType::Int:
    case ParamType::Float:
      s << std::setprecision(12) << "[" << *p.min << ", " << *p.max << "]";
      return s.str();
    case ParamType::Choice: {
      std::string out;
      for (const auto& c : p.choices) out += (out.empty() ? "`" : ", `") + c + "`";
      return out;
    }
    case ParamType::Path:
      return "file path (relative: to the graph file's folder)";
  }
  return "";
}

}  // namespace

std::string passReferenceMarkdown(const PassRegistry& registry) {
  std::ostringstream md;
  md << "# Pass reference\n\n"
     << "Generated from the passes' own declarations by `guidegraph passes --markdown`; "
        "a test keeps this file in sync.\n";
  for (const PassInfo* info : registry.all()) {
    std::unique_ptr<RenderPass> pass = registry.create(info->type, info->type, Json::object());
    Reflection reflection;
    pass->reflect(reflection);
    md << "\n## " << info->type << "\n\n" << info->description << "\n\n";
    md << "| port | direction | kind | notes |\n|---|---|---|---|\n";
    for (const PortDesc& p : reflection.ports()) {
      const char* dir = p.direction == PortDirection::Input    ? "in"
                        : p.direction == PortDirection::Output ? "out"
                                                               : "internal";
      md << "| `" << p.name << "` | " << dir << " | " << kindName(p) << " | " << p.doc
         << (p.optional ? " (optional)" : "") << " |\n";
    }
    if (!info->schema.params().empty()) {
      md << "\n| parameter | type | default | range | description |\n|---|---|---|---|---|\n";
      for (const ParamDesc& p : info->schema.params()) {
        md << "| `" << p.name << "` | " << paramTypeName(p.type) << " | `" << p.defaultValue.dump()
           << "` | " << rangeText(p) << " | " << p.doc << (p.recompiles ? " (recompiles)" : "")
           << " |\n";
      }
    }
  }
  return md.str();
}

namespace {

constexpr const char* kIdentifierPattern = "^[A-Za-z_][A-Za-z0-9_]*$";
constexpr const char* kEndpointPattern = "^[A-Za-z_][A-Za-z0-9_]*\\.[A-Za-z_][A-Za-z0-9_]*$";

Json paramJsonSchema(const ParamDesc& p) {
  Json s = Json::object();
  switch (p.type) {
    case ParamType::Bool:
      s["type"] = "boolean";
      break;
    case ParamType::Int:
      // JSON Schema's "integer" accepts 4.0, as the graph parser does.
      s["type"] = "integer";
      s["minimum"] = *p.min;
      s["maximum"] = *p.max;
      break;
    case ParamType::Float:
      s["type"] = "number";
      s["minimum"] = *p.min;
      s["maximum"] = *p.max;
      break;
    case ParamType::Choice:
      s["enum"] = p.choices;
      break;
    case ParamType::Path:
      s["type"] = "string";
      s["maxLength"] = kMaxPathParamBytes;
      break;
  }
  s["default"] = p.defaultValue;
  s["description"] = p.doc + (p.recompiles ? " (recompiles)" : "");
  return s;
}

Json passJsonSchema(const PassInfo& info) {
  Json params = Json::object();
  for (const ParamDesc& p : info.schema.params()) params[p.name] = paramJsonSchema(p);
  return {
      {"type", "object"},
      {"description", info.description},
      {"properties",
       {{"type", {{"const", info.type}}},
        {"params", {{"type", "object"}, {"properties", params}, {"additionalProperties", false}}}}},
      {"required", Json::array({"type"})},
      {"additionalProperties", false}};
}

Json edgeListJsonSchema(const std::string& description) {
  Json endpoint = {{"type", "string"}, {"pattern", kEndpointPattern}};
  return {{"type", "array"},
          {"description", description},
          {"items",
           {{"type", "array"},
            {"prefixItems", {endpoint, endpoint}},
            {"minItems", 2},
            {"maxItems", 2}}}};
}

Json importJsonSchema() {
  std::vector<std::string> formats;
  for (int f = int(Format::Unknown) + 1; f <= int(Format::D32F); ++f)
    formats.emplace_back(formatName(Format(f)));
  Json textureImport = Json::object();
  textureImport["properties"]["kind"]["const"] = "texture";
  textureImport["required"] = Json::array({"format"});
  // A buffer import names its kind and has neither a format nor a scale.
  Json bufferImport = Json::object();
  bufferImport["properties"]["kind"]["const"] = "buffer";
  bufferImport["required"] = Json::array({"kind"});
  bufferImport["properties"]["format"] = false;
  bufferImport["properties"]["scale"] = false;
  return {{"type", "object"},
          {"description", "A resource the host binds; edges name it \"imports.<name>\"."},
          {"properties",
           {{"kind", {{"enum", {"texture", "buffer"}}, {"default", "texture"}}},
            {"format", {{"enum", formats}}},
            {"scale", {{"type", "number"}, {"exclusiveMinimum", 0}, {"maximum", 16}}},
            {"description", {{"type", "string"}}}}},
          {"additionalProperties", false},
          {"oneOf", {textureImport, bufferImport}}};
}

}  // namespace

Json graphJsonSchema(const PassRegistry& registry) {
  Json defs = Json::object();
  // One if/then per registered type, so an editor reports the parameters of the type named;
  // other types (plugins not loaded when this was generated) are left to the runtime.
  Json byType = Json::array();
  for (const PassInfo* info : registry.all()) {
    defs[info->type] = passJsonSchema(*info);
    Json rule = Json::object();
    rule["if"]["properties"]["type"]["const"] = info->type;
    rule["then"]["$ref"] = "#/$defs/" + info->type;
    byType.push_back(rule);
  }
  Json passObject = {{"type", "object"},
                     {"required", Json::array({"type"})},
                     {"properties", {{"type", {{"type", "string"}}}}},
                     {"allOf", byType}};
  return {{"$schema", "https://json-schema.org/draft/2020-12/schema"},
          {"$id", "https://guidegraph.dev/schema/graph.schema.json"},
          {"title", "guidegraph render graph"},
          {"description",
           "Generated by `guidegraph passes --json-schema graph` (docs/graph-format.md)."},
          {"type", "object"},
          {"properties",
           {{"$schema", {{"type", "string"}}},
            {"name", {{"type", "string"}}},
            {"description", {{"description", "Free text for readers; any type."}}},
            {"passes",
             {{"type", "object"},
              {"minProperties", 1},
              {"propertyNames", {{"pattern", kIdentifierPattern}, {"not", {{"const", "imports"}}}}},
              {"additionalProperties", passObject}}},
            {"imports",
             {{"type", "object"},
              {"propertyNames", {{"pattern", kIdentifierPattern}}},
              {"additionalProperties", importJsonSchema()}}},
            {"edges", edgeListJsonSchema("Pairs [\"pass.output\", \"pass.input\"].")},
            {"history",
             edgeListJsonSchema("Pairs [\"pass.output\", \"pass.input\"] read one frame late.")},
            {"outputs",
             {{"type", "array"},
              {"minItems", 1},
              {"uniqueItems", true},
              {"items", {{"type", "string"}, {"pattern", kEndpointPattern}}}}}}},
          {"required", Json::array({"passes"})},
          {"additionalProperties", false},
          {"$defs", defs}};
}

}  // namespace guidegraph
