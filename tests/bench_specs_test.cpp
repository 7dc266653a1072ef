// The shipped bench specs (samples/bench/) checked without running them: a renamed parameter
// or scene breaks its spec here, not an hour into a bench.
#include <fstream>

#include "commands.h"
#include "test_common.h"

namespace guidegraph::test {
namespace {

using ::testing::HasSubstr;

// bench-ceiling specs are named ceiling*.json; every other spec is bench-quality's.
void checkSpec(const std::filesystem::path& file, PassRegistry& registry) {
  if (file.stem().string().rfind("ceiling", 0) == 0)
    cli::checkCeilingSpec(file, registry);
  else
    cli::checkQualitySpec(file, registry);
}

std::string errorOf(const std::filesystem::path& file, PassRegistry& registry) {
  try {
    checkSpec(file, registry);
  } catch (const Error& e) {
    return e.what();
  }
  return "";
}

TEST(BenchSpecs, EveryShippedSpecChecks) {
  PassRegistry registry;
  registerAllPasses(registry);
  int checked = 0;
  for (const auto& entry : std::filesystem::directory_iterator(sourceDir() / "samples" / "bench")) {
    if (entry.path().extension() != ".json") continue;
    EXPECT_EQ(errorOf(entry.path(), registry), "") << entry.path();
    ++checked;
  }
  EXPECT_GE(checked, 14);
}

// The check fails where a run would: an unknown parameter, a value out of range, an unknown
// pass, a missing scene; each error names the spec, the configuration and the field.
TEST(BenchSpecs, ACheckNamesWhatIsWrong) {
  PassRegistry registry;
  registerAllPasses(registry);
  auto dir = tempDir("bench-specs");
  auto write = [&](const std::string& name, const std::string& text) {
    std::ofstream(dir / name) << text;
    return dir / name;
  };
  auto quality = [](const std::string& params, const std::string& scene) {
    return R"({"name": "q", "scenes": [")" + scene +
           R"("], "configs": [{"name": "pt", "graph": "pt.json", "output": "trace.color"},
           {"name": "bad", "graph": "pg.json", "output": "trace.color", "params": [)" +
           params + "]}]}";
  };
  EXPECT_EQ(errorOf(write("good.json", quality(R"("train.window=9")", "cornell-box")), registry),
            "");
  std::string unknown =
      errorOf(write("unknown.json", quality(R"("train.noSuchParam=1")", "cornell-box")), registry);
  EXPECT_THAT(unknown,
              HasSubstr("unknown.json: configs[1] (bad): passes.train.params.noSuchParam"));
  EXPECT_THAT(
      errorOf(write("range.json", quality(R"("train.maxWeight=2")", "cornell-box")), registry),
      HasSubstr("range.json: configs[1] (bad): passes.train.params.maxWeight"));
  EXPECT_THAT(errorOf(write("pass.json", quality(R"("nosuchpass.x=1")", "cornell-box")), registry),
              HasSubstr("pass.json: configs[1] (bad)"));
  EXPECT_THAT(errorOf(write("scene.json", quality("", "no-such-scene")), registry),
              HasSubstr("scene.json: scenes[0]: no scene 'no-such-scene'"));
  EXPECT_THAT(errorOf(write("baseline.json", R"({"scenes": ["cornell-box"], "configs": [
                            {"name": "pt"}, {"name": "pg", "baseline": "pt-svgf"}]})"),
                      registry),
              HasSubstr("baseline.json: configs[1].baseline: no configuration named 'pt-svgf'"));
  EXPECT_THAT(errorOf(write("seeds.json", R"({"scenes": ["cornell-box"], "seeds": 0,
                            "configs": [{"name": "pt"}]})"),
                      registry),
              HasSubstr("seeds.json: seeds: expected a whole number in [1, 64]"));
  EXPECT_THAT(errorOf(write("ceiling-bad.json",
                            R"({"scenes": ["cornell-box"], "configs": [{"name": "pg",
                            "params": ["trace.maxBounces=0"]}]})"),
                      registry),
              HasSubstr("ceiling-bad.json: configs[0] (pg): passes.trace.params.maxBounces"));
}

}  // namespace
}  // namespace guidegraph::test
