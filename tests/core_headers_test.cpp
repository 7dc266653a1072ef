// The core (rendergraph/include) must read without the scene library: graph.h and pass.h,
// and every header they include, are core headers, none of rendergraph/scene/include.
#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>
#include <regex>
#include <set>
#include <string>
#include <vector>

namespace guidegraph::test {
namespace {

const std::filesystem::path kCoreHeaders =
    std::filesystem::path(GUIDEGRAPH_TEST_SOURCE_DIR) / "rendergraph" / "include";

// The "guidegraph/..." headers `header` includes, directly or through one another.
std::set<std::string> includedGuidegraphHeaders(const std::string& header) {
  std::set<std::string> seen;
  std::vector<std::string> pending{header};
  const std::regex include(R"(^\s*#\s*include\s*"(guidegraph/[^"]+)\")");
  while (!pending.empty()) {
    std::string name = pending.back();
    pending.pop_back();
    std::ifstream in(kCoreHeaders / name);
    if (!in) continue;  // not a core header: reported by the caller
    for (std::string line; std::getline(in, line);) {
      std::smatch m;
      if (std::regex_search(line, m, include) && seen.insert(m[1]).second) pending.push_back(m[1]);
    }
  }
  return seen;
}

TEST(CoreHeaders, GraphAndPassIncludeOnlyCoreHeaders) {
  for (const char* header : {"guidegraph/graph.h", "guidegraph/pass.h"}) {
    ASSERT_TRUE(std::filesystem::exists(kCoreHeaders / header)) << header;
    for (const std::string& included : includedGuidegraphHeaders(header)) {
      EXPECT_TRUE(std::filesystem::exists(kCoreHeaders / included))
          << header << " includes " << included << ", which is not a core header";
      EXPECT_NE(included, "guidegraph/scene.h") << header;
      EXPECT_NE(included, "guidegraph/gpu_scene.h") << header;
    }
  }
}

}  // namespace
}  // namespace guidegraph::test
