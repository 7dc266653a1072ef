// Pass types by name. Passes come from plugins (shared libraries exporting
// guidegraphRegisterPlugin) or from a host that links a pass library and registers it.
#pragma once

#include <filesystem>
#include <functional>
#include <map>
#include <memory>
#include <string>
#include <vector>

#include "guidegraph/params.h"
#include "guidegraph/pass.h"

#if defined(_WIN32)
#define GUIDEGRAPH_PLUGIN_EXPORT extern "C" __declspec(dllexport)
#else
#define GUIDEGRAPH_PLUGIN_EXPORT extern "C" __attribute__((visibility("default")))
#endif

namespace guidegraph {

struct PassInfo {
  std::string type;
  std::string description;
  ParamSchema schema;
  std::function<std::unique_ptr<RenderPass>()> factory;
  std::string origin;  // plugin file, or "linked"
};

class PassRegistry {
 public:
  PassRegistry();
  ~PassRegistry();
  PassRegistry(const PassRegistry&) = delete;
  PassRegistry& operator=(const PassRegistry&) = delete;

  // Registers a pass class T that provides `static ParamSchema schema()`.
  template <typename T>
  void add(const std::string& type, const std::string& description) {
    addFactory(type, description, T::schema(), [] { return std::make_unique<T>(); });
  }
  void addFactory(const std::string& type, const std::string& description, ParamSchema schema,
                  std::function<std::unique_ptr<RenderPass>()> factory);

  // Loads one plugin file; throws naming the file if it cannot be opened or lacks the entry.
  void loadPlugin(const std::filesystem::path& file);
  // Loads every plugin (*.so) in a folder; returns how many were loaded.
  size_t loadPluginFolder(const std::filesystem::path& folder);
  // Folders searched by loadDefaultPlugins and for an unknown type: $GUIDEGRAPH_PLUGIN_PATH,
  // then <exe>/../plugins and <exe>/../lib/guidegraph/plugins, then (in an installed tree)
  // guidegraph/plugins beside libguidegraph.so.
  static std::vector<std::filesystem::path> defaultPluginFolders();
  void loadDefaultPlugins();
  // For an unregistered type, tries a plugin file named after it (as Falcor does).
  bool tryLoadPluginFor(const std::string& type);

  const PassInfo* find(const std::string& type) const;
  std::vector<const PassInfo*> all() const;

  // Creates a pass with validated params (defaults filled in). A value that does not fit its
  // declaration is an Error "<where>.<param>: <what was expected>"; `where` defaults to
  // "<name>.params".
  std::unique_ptr<RenderPass> create(const std::string& type, const std::string& name,
                                     const Json& params, std::string where = "") const;

 private:
  std::map<std::string, PassInfo> passes_;
  std::vector<void*> libraries_;
  std::string loadingOrigin_ = "linked";
};

// Writes the Markdown pass reference (docs/passes.md) for every registered pass.
std::string passReferenceMarkdown(const PassRegistry& registry);

// A JSON Schema (draft 2020-12) of graph files (docs/schema/graph.schema.json), built from the
// registered passes' parameter schemas, so that editors can check and complete graph JSON. It
// checks each pass's type and parameters; what needs the whole graph (ports, formats, cycles)
// is left to `guidegraph graph`.
Json graphJsonSchema(const PassRegistry& registry);

}  // namespace guidegraph

// The one function a plugin exports.
using GuidegraphRegisterPluginFn = void (*)(guidegraph::PassRegistry&);
