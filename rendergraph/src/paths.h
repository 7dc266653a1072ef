// Where the runtime finds its shaders, plugins and cache.
#pragma once

#include <filesystem>
#include <vector>

#include "guidegraph/folders.h"  // executableDir, defaultCacheDir

namespace guidegraph {

// The folder of the loaded libguidegraph.so (empty if unknown).
std::filesystem::path libraryDir();
// <libdir>/guidegraph/plugins of an installed tree, where it exists.
std::vector<std::filesystem::path> installedPluginFolders();
std::vector<std::filesystem::path> defaultShaderRoots();

}  // namespace guidegraph
