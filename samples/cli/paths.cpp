#include "paths.h"

#include <filesystem>

namespace guidegraph::cli {

namespace {

// <exe>/../share/guidegraph/<what> of an installed tree, or "" where there is none.
std::string installedShare(const char* what) {
  std::filesystem::path installed = executableDir() / ".." / "share" / "guidegraph" / what;
  return std::filesystem::is_directory(installed) ? installed.lexically_normal().string() : "";
}

}  // namespace

std::string graphsDir() {
  std::string installed = installedShare("graphs");
  return installed.empty() ? GUIDEGRAPH_SOURCE_GRAPH_DIR : installed;
}

std::string passesDir() {
  std::string installed = installedShare("shaders");
  if (!installed.empty()) return installed;
  return (std::filesystem::path(GUIDEGRAPH_SOURCE_GRAPH_DIR) / ".." / "passes")
      .lexically_normal()
      .string();
}

std::string venvPython() {
  return (std::filesystem::path(graphsDir()) / ".." / ".venv" / "bin" / "python").string();
}

std::string scriptPath(const std::string& name) {
  return (std::filesystem::path(graphsDir()) / ".." / "scripts" / name).string();
}

}  // namespace guidegraph::cli
