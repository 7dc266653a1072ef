#include "guidegraph/registry.h"

#include <dlfcn.h>

#include <algorithm>
#include <iomanip>
#include <cstdlib>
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
                                                 const Json& params) const {
  const PassInfo* info = find(type);
  if (!info) throw Error("unknown pass type '" + type + "'");
  Json values = Json::object();
  for (const ParamDesc& p : info->schema.params()) values[p.name] = p.defaultValue;
  for (const auto& [key, value] : params.items()) {
    std::string problem = info->schema.check(key, value);
    if (!problem.empty()) throw Error(name + ".params." + key + ": " + problem);
    // Integers given as 4.0 are stored as integers, so getInt and docs agree.
    const ParamDesc* desc = info->schema.find(key);
    values[key] = desc->type == ParamType::Int ? Json(int64_t(value.get<double>())) : value;
  }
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

}  // namespace guidegraph
