// Where the runtime finds its shaders, plugins and cache.
#pragma once

#include <filesystem>
#include <vector>

namespace guidegraph {

std::filesystem::path executableDir();
// The folder of the loaded libguidegraph.so (empty if unknown).
std::filesystem::path libraryDir();
// <libdir>/guidegraph/plugins of an installed tree, where it exists.
std::vector<std::filesystem::path> installedPluginFolders();
std::vector<std::filesystem::path> defaultShaderRoots();
std::filesystem::path defaultCacheDir();

}  // namespace guidegraph
