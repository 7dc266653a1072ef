// Folders the runtime and its tools share, so every program finds the same ones.
#pragma once

#include <filesystem>

namespace guidegraph {

// The folder of the running executable (/proc/self/exe; the working directory if unknown).
std::filesystem::path executableDir();
// $GUIDEGRAPH_CACHE_DIR, else $XDG_CACHE_HOME/guidegraph, else ~/.cache/guidegraph (a temporary
// folder without HOME). SPIR-V goes in spirv/, the CLI's references in references/.
std::filesystem::path defaultCacheDir();

}  // namespace guidegraph
