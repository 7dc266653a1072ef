// The manifest of `guidegraph test` (docs/testing.md, docs/schema/test-manifest.schema.json):
// cases, each a graph on a scene, and the outputs each checks with a mode.
#pragma once

#include <cstdint>
#include <filesystem>
#include <string>
#include <vector>

namespace guidegraph::cli {

enum class CheckMode { Exact, Tolerance, Statistical };

struct CheckSpec {
  std::string where;   // JSON path in the manifest, "cases[2].checks[0]"
  std::string output;  // "pass.port"
  CheckMode mode = CheckMode::Exact;
  std::string metric;  // tolerance: max_abs, mean_abs, rmse or relmse
  double bound = 0;    // tolerance: the largest metric value that passes
  // statistical: block size in pixels, significance level of the case's family of tests, and
  // the largest variance ratio test / golden that passes (0: no variance check).
  uint32_t block = 8;
  double alpha = 0.001;
  double maxVarianceRatio = 0;
};

struct CaseSpec {
  std::string where;  // "cases[2]"
  std::string name;
  std::filesystem::path graph;       // absolute
  std::filesystem::path scene;       // absolute; empty for none
  std::string graphText, sceneText;  // the manifest's own spelling (relative to it)
  uint32_t width = 48, height = 27;
  uint32_t frames = 4;
  uint32_t seeds = 16;        // renders per statistical check in a test run
  uint32_t seedBase = 0;      // their seeds: seedBase, seedBase + 1, ...
  uint32_t goldenSeeds = 32;  // renders that --update averages
  uint32_t goldenSeedBase = 1000000;
  uint32_t deterministicSeed = 0;  // the seed of exact and tolerance checks (test and golden)
  uint32_t averageFrames = 1;      // statistical samples: mean of the last K frames
  bool animate = false;
  double fps = 30.0;
  std::vector<std::string> params;  // "pass.name=value"
  std::vector<CheckSpec> checks;
  bool hasStatistical() const;
  bool hasDeterministic() const;
};

struct Manifest {
  std::filesystem::path file;
  std::filesystem::path goldens;  // absolute folder of the goldens
  std::vector<CaseSpec> cases;
};

// Reads and checks a manifest; throws Error "FILE: json.path: expected ..., got ...". Checks only
// the manifest's own shape and files; the graphs' passes are checked by the runner.
Manifest loadManifest(const std::filesystem::path& file);

// Shell-style pattern (* and ?) against a case name; a pattern without * or ? must match whole.
bool matchesFilter(const std::string& pattern, const std::string& name);

const char* modeName(CheckMode mode);

}  // namespace guidegraph::cli
