// `guidegraph test MANIFEST.json`: graph-level regression tests against goldens (docs/testing.md).
#pragma once

#include <cstdint>
#include <string>
#include <vector>

#include "commands.h"
#include "graph_test_golden.h"
#include "graph_test_manifest.h"

namespace guidegraph::cli {

struct TestOptions {
  std::string manifest;
  bool update = false;    // write the goldens instead of testing against them
  std::string junit;      // JUnit XML file, when not empty
  std::string report;     // folder for report.md and its PNGs, when not empty
  std::string filter;     // shell pattern of case names, when not empty
  int64_t seedBase = -1;  // >= 0: replaces every case's seed_base
  // Measuring the verdict (docs/testing.md): each case's test run `repeat` times, run r with
  // seed base (seed_base or --seed-base) + r x seeds; and overrides applied after the cases'
  // own params, not part of what goldens record (a deliberate change to test the test with).
  uint32_t repeat = 1;
  std::vector<std::string> params;
};

// One check's outcome, with what a report shows of it.
struct CheckResult {
  const CheckSpec* spec = nullptr;
  bool passed = false;
  std::string summary;
  bool display = false;     // the output is an 8-bit display image (shown as is)
  Image reference, result;  // the golden's image and this run's (mean over seeds: statistical)
  // statistical: per block, Holm-adjusted p-value of the mean test and variance ratio test/golden
  uint32_t blocksX = 0, blocksY = 0, block = 0;
  std::vector<double> blockP, blockVarianceRatio;
};

struct CaseResult {
  const CaseSpec* spec = nullptr;
  enum class Status { Pass, Fail, Error } status = Status::Pass;
  std::string message;  // the error, or the first failure
  double seconds = 0;
  std::vector<CheckResult> checks;
};

int graphTest(const CommonOptions& common, const TestOptions& options);

// The verdicts, pure: a deterministic check of `result` against `reference`, and a statistical
// one of test block statistics against the golden's (Welch per block and the pooled variance
// ratio, Holm-corrected together at the check's alpha).
void judgeDeterministic(const CheckSpec& spec, CheckResult& r);
void judgeStatistical(const CheckSpec& spec, const BlockStats& test, const BlockStats& golden,
                      CheckResult& r);

// Reports (graph_test_report.cpp).
void writeJUnit(const std::string& file, const std::string& suite,
                const std::vector<CaseResult>& results);
void writeMarkdownReport(const std::string& dir, const std::string& manifest,
                         const std::vector<CaseResult>& results, const std::string& device);

}  // namespace guidegraph::cli
