// The core (rendergraph/include) must read without the scene library: graph.h and pass.h,
// and every header they include, are core headers, none of rendergraph/scene/include.
#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>
#include <nlohmann/json.hpp>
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

// A merge left half done: no source or document keeps git's conflict markers (built here so
// that this file holds none).
TEST(Repository, NoFileKeepsMergeConflictMarkers) {
  const std::string ours = std::string(7, '<') + " ", theirs = std::string(7, '>') + " ",
                    middle = std::string(7, '=');
  const std::filesystem::path root(GUIDEGRAPH_TEST_SOURCE_DIR);
  const std::set<std::string> extensions = {".md",   ".h",  ".cpp", ".glsl", ".comp", ".vert",
                                            ".frag", ".py", ".sh",  ".json", ".txt",  ".cmake"};
  int files = 0;
  for (const char* folder :
       {"docs", "graphs", "passes", "rendergraph", "samples", "scripts", "tests", ".ci"}) {
    for (const auto& entry : std::filesystem::recursive_directory_iterator(root / folder)) {
      if (!entry.is_regular_file() || !extensions.count(entry.path().extension().string()))
        continue;
      ++files;
      std::ifstream in(entry.path());
      int number = 0;
      for (std::string line; std::getline(in, line);) {
        ++number;
        EXPECT_FALSE(line.rfind(ours, 0) == 0 || line.rfind(theirs, 0) == 0 || line == middle)
            << entry.path().string() << ":" << number << ": " << line;
      }
    }
  }
  EXPECT_GT(files, 100);
}

// scripts/mutate.py's mutants (tests/mutants.json) each replace one text in one file: a
// refactor that rewrites that text would leave its mutant testing nothing.
TEST(Repository, EveryMutantStillFindsItsTextOnce) {
  const std::filesystem::path root(GUIDEGRAPH_TEST_SOURCE_DIR);
  std::ifstream in(root / "tests" / "mutants.json");
  nlohmann::json mutants = nlohmann::json::parse(in);
  ASSERT_GT(mutants.size(), 30u);
  for (const nlohmann::json& m : mutants) {
    std::string id = m.at("id"), file = m.at("file"), old = m.at("old");
    std::ifstream source(root / file, std::ios::binary);
    ASSERT_TRUE(source.good()) << id << ": " << file;
    std::string text((std::istreambuf_iterator<char>(source)), std::istreambuf_iterator<char>());
    size_t first = text.find(old);
    EXPECT_NE(first, std::string::npos) << id << ": its text is gone from " << file;
    if (first != std::string::npos) {
      EXPECT_EQ(text.find(old, first + 1), std::string::npos) << id << ": twice in " << file;
    }
  }
}

}  // namespace
}  // namespace guidegraph::test
