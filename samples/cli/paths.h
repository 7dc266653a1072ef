// The folders and files the guidegraph command uses, in one place. The executable's folder
// and the cache folder are the runtime's (guidegraph/folders.h), so the CLI and the library
// never disagree about them.
#pragma once

#include <string>

#include "guidegraph/folders.h"

namespace guidegraph::cli {

// The folder of the shipped graphs (installed share folder, else the source tree's graphs/).
std::string graphsDir();
// The shader sources (passes/), part of reference cache keys.
std::string passesDir();
// The project's Python (.venv, scripts/setup-python.sh) and its plotting scripts (scripts/).
std::string venvPython();
std::string scriptPath(const std::string& name);

}  // namespace guidegraph::cli
