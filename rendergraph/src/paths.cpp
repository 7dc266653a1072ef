#include "paths.h"

#include <dlfcn.h>

#include <algorithm>
#include <cstdlib>
#include <sstream>

namespace guidegraph {

std::filesystem::path executableDir() {
  std::error_code ec;
  std::filesystem::path exe = std::filesystem::read_symlink("/proc/self/exe", ec);
  return ec ? std::filesystem::current_path() : exe.parent_path();
}

std::filesystem::path libraryDir() {
  Dl_info info{};
  // Any function of this library names the file it was loaded from.
  if (dladdr(reinterpret_cast<void*>(&libraryDir), &info) && info.dli_fname) {
    std::error_code ec;
    std::filesystem::path file = std::filesystem::canonical(info.dli_fname, ec);
    if (!ec) return file.parent_path();
  }
  return {};
}

std::vector<std::filesystem::path> installedPluginFolders() {
  std::vector<std::filesystem::path> folders;
  std::filesystem::path lib = libraryDir();
#ifdef GUIDEGRAPH_LIB_TO_PLUGINS
  if (!lib.empty() && std::filesystem::is_directory(lib / GUIDEGRAPH_LIB_TO_PLUGINS))
    folders.push_back((lib / GUIDEGRAPH_LIB_TO_PLUGINS).lexically_normal());
#endif
  return folders;
}

std::vector<std::filesystem::path> defaultShaderRoots() {
  std::vector<std::filesystem::path> roots;
  if (const char* env = std::getenv("GUIDEGRAPH_SHADER_PATH")) {
    std::istringstream list(env);
    std::string item;
    while (std::getline(list, item, ':')) {
      if (!item.empty()) roots.emplace_back(item);
    }
  }
  // Installed layout first, so an installed tree never reads a stale source checkout.
  std::filesystem::path installed = executableDir() / ".." / "share" / "guidegraph" / "shaders";
  if (std::filesystem::is_directory(installed)) roots.push_back(installed.lexically_normal());
#ifdef GUIDEGRAPH_LIB_TO_SHADERS
  // Beside the installed library, wherever the host executable lives.
  std::filesystem::path lib = libraryDir();
  if (!lib.empty() && std::filesystem::is_directory(lib / GUIDEGRAPH_LIB_TO_SHADERS)) {
    std::filesystem::path root = (lib / GUIDEGRAPH_LIB_TO_SHADERS).lexically_normal();
    if (std::find(roots.begin(), roots.end(), root) == roots.end()) roots.push_back(root);
  }
#endif
#ifdef GUIDEGRAPH_SOURCE_SHADER_DIR
  roots.emplace_back(GUIDEGRAPH_SOURCE_SHADER_DIR);
#endif
  return roots;
}

std::filesystem::path defaultCacheDir() {
  if (const char* env = std::getenv("GUIDEGRAPH_CACHE_DIR")) return env;
  if (const char* xdg = std::getenv("XDG_CACHE_HOME"))
    return std::filesystem::path(xdg) / "guidegraph";
  if (const char* home = std::getenv("HOME"))
    return std::filesystem::path(home) / ".cache" / "guidegraph";
  return std::filesystem::temp_directory_path() / "guidegraph-cache";
}

}  // namespace guidegraph
