// `guidegraph test` end to end on small graphs: --update writes goldens, an unchanged run passes,
// a biased one fails with a report, and bad goldens are named errors.
#include <sys/wait.h>

#include <array>
#include <cstdio>
#include <fstream>
#include <sstream>

#include "graph_test_golden.h"
#include "guidegraph/gpu_scene.h"
#include "guidegraph/image_io.h"
#include "guidegraph/resource.h"
#include "test_common.h"

namespace guidegraph::test {
namespace {

using ::testing::HasSubstr;

struct CliRun {
  int code = -1;
  std::string output;
};

CliRun cli(const std::string& args) {
  std::string command = std::string(GUIDEGRAPH_TEST_CLI) + " test " + args + " --validate 2>&1";
  CliRun r;
  FILE* pipe = popen(command.c_str(), "r");
  if (!pipe) return r;
  std::array<char, 4096> buffer;
  size_t n;
  while ((n = fread(buffer.data(), 1, buffer.size(), pipe)) > 0) r.output.append(buffer.data(), n);
  int status = pclose(pipe);
  r.code = WIFEXITED(status) ? WEXITSTATUS(status) : -1;
  return r;
}

std::string readText(const std::filesystem::path& file) {
  std::ifstream in(file);
  std::stringstream s;
  s << in.rdbuf();
  return s.str();
}

// A manifest of one case on graphs/pattern.json: the tone-mapped image exactly, the noisy
// accumulation statistically.
std::filesystem::path writeManifest(const std::filesystem::path& dir,
                                    const std::string& extra = "") {
  auto file = dir / "manifest.json";
  std::ofstream(file) << R"({"cases": [{"name": "pattern", "graph": ")" +
                             (sourceDir() / "graphs" / "pattern.json").string() +
                             R"(", "size": "24x16", "frames": 2, "seeds": 8, "alpha": 0.01)" +
                             extra + R"(,
    "checks": [{"output": "tonemap.output", "mode": "exact"},
               {"output": "source.color", "mode": "statistical", "max_variance_ratio": 1.5}]}]})";
  return file;
}

TEST(GraphTestCli, UpdateThenPassThenCatchABiasedGolden) {
  auto dir = tempDir("graph-test-cli");
  auto manifest = writeManifest(dir);
  CliRun missing = cli(manifest.string());
  EXPECT_EQ(missing.code, 1) << missing.output;
  EXPECT_THAT(missing.output, HasSubstr("golden.json: missing golden of case \"pattern\""));

  CliRun update = cli(manifest.string() + " --update");
  ASSERT_EQ(update.code, 0) << update.output;
  EXPECT_THAT(update.output, HasSubstr("UPDATED pattern"));
  auto golden = dir / "goldens" / "pattern";
  EXPECT_TRUE(std::filesystem::exists(golden / "golden.json"));
  EXPECT_TRUE(std::filesystem::exists(golden / "source.color.blocks"));
  EXPECT_TRUE(std::filesystem::exists(golden / "tonemap.output.exr"));

  CliRun pass = cli(manifest.string() + " --junit " + (dir / "junit.xml").string());
  EXPECT_EQ(pass.code, 0) << pass.output;
  EXPECT_THAT(pass.output, HasSubstr("PASS    pattern"));
  EXPECT_THAT(readText(dir / "junit.xml"),
              HasSubstr("<testcase classname=\"manifest\" name=\"pattern\""));
  EXPECT_EQ(cli(manifest.string() + " --seed-base 777").code, 0);

  // A 5% brighter golden: the statistical check fails, the exact one passes.
  cli::BlockStats stats = cli::readBlockStats(golden / "source.color.blocks");
  for (auto& b : stats.blocks) b.mean *= 1.05;
  cli::writeBlockStats(golden / "source.color.blocks", stats);
  CliRun fail = cli(manifest.string() + " --report " + (dir / "report").string() + " --junit " +
                    (dir / "junit.xml").string());
  EXPECT_EQ(fail.code, 1) << fail.output;
  EXPECT_THAT(fail.output, HasSubstr("FAIL    pattern"));
  EXPECT_THAT(fail.output, HasSubstr("ok   tonemap.output [exact]: identical"));
  EXPECT_THAT(fail.output, HasSubstr("FAIL source.color [statistical]"));
  EXPECT_THAT(readText(dir / "junit.xml"), HasSubstr("<failure message=\"source.color"));
  EXPECT_THAT(readText(dir / "report" / "report.md"),
              HasSubstr("pattern.source.color.pvalues.png"));
  EXPECT_TRUE(std::filesystem::exists(dir / "report" / "pattern.source.color.pvalues.png"));
  EXPECT_TRUE(std::filesystem::exists(dir / "report" / "pattern.source.color.difference.png"));

  // Updating again reports the change and restores a passing golden.
  CliRun again = cli(manifest.string() + " --update");
  EXPECT_EQ(again.code, 0) << again.output;
  EXPECT_THAT(again.output, HasSubstr("source.color: changed"));
  EXPECT_EQ(cli(manifest.string()).code, 0);

  // Other inputs than the golden's, or another device: named errors.
  writeManifest(dir, R"(, "params": ["source.intensity=1.02"])");
  CliRun stale = cli(manifest.string());
  EXPECT_EQ(stale.code, 1);
  EXPECT_THAT(stale.output, HasSubstr("golden.json: inputs.params: expected [] (the golden's), "
                                      "got [\"source.intensity=1.02\"] (now)"));
  writeManifest(dir);
  std::string json = readText(golden / "golden.json");
  json.replace(json.find("\"device\": \""), 11, "\"device\": \"another GPU ");
  std::ofstream(golden / "golden.json") << json;
  CliRun device = cli(manifest.string());
  EXPECT_EQ(device.code, 1);
  EXPECT_THAT(device.output, HasSubstr("golden.json: device: expected"));
  EXPECT_THAT(cli(manifest.string() + " --filter nothing*").output,
              HasSubstr("--filter 'nothing*': matches no case"));
}

TEST(GraphTestCli, NonFiniteOutputsAreNamedErrors) {
  auto dir = tempDir("graph-test-nan");
  Image image{4, 4, 4, std::vector<float>(64, 0.5f)};
  image.pixels[4 * 5 + 1] = NAN;
  saveImage(dir / "nan.exr", image);
  std::ofstream(dir / "nan.json") << R"({"passes": {"load": {"type": "ImageLoader",
      "params": {"file": "nan.exr"}}}, "edges": [], "outputs": ["load.color"]})";
  std::ofstream(dir / "manifest.json") << R"({"cases": [{"name": "nan", "graph": "nan.json",
      "size": "4x4", "frames": 1, "checks": [{"output": "load.color", "mode": "exact"}]}]})";
  CliRun r = cli((dir / "manifest.json").string() + " --update");
  EXPECT_EQ(r.code, 1) << r.output;
  EXPECT_THAT(r.output, HasSubstr("output load.color, seed 0: 1 value(s) are NaN or infinite "
                                  "(first at pixel (1, 1))"));
}

TEST(GraphTestCli, BadManifestsFailBeforeRendering) {
  auto dir = tempDir("graph-test-bad");
  std::ofstream(dir / "m.json")
      << R"({"cases": [{"name": "x", "graph": ")" +
             (sourceDir() / "graphs" / "pattern.json").string() +
             R"(", "checks": [{"output": "nosuch.color", "mode": "exact"}]}]})";
  CliRun r = cli((dir / "m.json").string());
  EXPECT_EQ(r.code, 1);
  EXPECT_THAT(r.output, HasSubstr("m.json: cases[0].checks[0].output: expected \"pass.port\" of a "
                                  "pass in "));
  EXPECT_THAT(r.output, HasSubstr("got \"nosuch.color\" (no pass 'nosuch')"));
}

// guidegraph test renders every seed of a case with one graph (setSeed + reset): the frames must
// be those of a graph built with that seed, whatever ran before.
class GraphSeedReuse : public GraphTest {};

TEST_F(GraphSeedReuse, ResetWithANewSeedRendersAsAFreshGraph) {
  auto scene = providedScene("cornell-indirect");
  GpuScene gpuScene(device, scene);
  for (const char* name : {"pg_world_svgf.json", "reference.json", "pg_debug.json"}) {
    GraphDesc desc = GraphDesc::load(sourceDir() / "graphs" / name);
    desc.markOutput("trace.color");
    GraphOptions options;
    options.width = 24;
    options.height = 16;
    options.scene = &gpuScene;
    options.seed = 9;
    Graph reused(device, registry, *shaders, desc, options);
    reused.setCamera(scene->cameraAt(0.5f));
    for (int f = 0; f < 3; ++f) reused.execute();
    reused.setSeed(5);
    reused.reset();
    reused.setCamera(scene->camera);
    options.seed = 5;
    Graph fresh(device, registry, *shaders, desc, options);
    EXPECT_EQ(reused.seed(), 5u);
    for (int f = 0; f < 3; ++f) {
      reused.execute();
      fresh.execute();
      for (const std::string& output : fresh.outputs()) {
        if (fresh.isBuffer(output)) continue;
        EXPECT_EQ(readTexture(device, reused.texture(output)),
                  readTexture(device, fresh.texture(output)))
            << name << " " << output << " frame " << f;
      }
    }
  }
}

}  // namespace
}  // namespace guidegraph::test
