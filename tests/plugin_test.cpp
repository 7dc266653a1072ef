// Passes load as plugins (Falcor style) and the guidegraph command behaves: exit codes and
// one-line reasons.
#include <sys/wait.h>

#include <algorithm>
#include <array>
#include <cstdio>
#include <fstream>
#include <map>
#include <sstream>
#include <string>
#include <vector>

#include "guidegraph/image_io.h"
#include "test_common.h"

namespace guidegraph::test {
namespace {

using ::testing::HasSubstr;

TEST(Plugins, LoadFromFolderRegistersEveryPass) {
  PassRegistry registry;
  size_t loaded = registry.loadPluginFolder(GUIDEGRAPH_TEST_PLUGIN_DIR);
  EXPECT_EQ(loaded, registry.all().size());  // one pass per plugin
  for (const char* type : {"ToneMap", "Accumulate", "TestPattern"}) {
    const PassInfo* info = registry.find(type);
    ASSERT_NE(info, nullptr) << type;
    EXPECT_THAT(info->origin, HasSubstr(std::string(type) + ".so"));
  }
}

TEST(Plugins, MissingAndInvalidPluginFilesAreErrors) {
  PassRegistry registry;
  EXPECT_THROW(registry.loadPlugin("/nonexistent/Foo.so"), Error);
  auto junk = tempDir("plugins") / "Junk.so";
  std::ofstream(junk) << "not a library";
  try {
    registry.loadPlugin(junk);
    FAIL();
  } catch (const Error& e) {
    EXPECT_THAT(std::string(e.what()), HasSubstr(junk.string() + ": cannot load plugin"));
  }
}

TEST(Plugins, LibraryWithoutEntryPointIsRejected) {
  PassRegistry registry;
  // The runtime library itself is a valid shared object without the plugin entry point.
  auto runtime =
      std::filesystem::path(GUIDEGRAPH_TEST_PLUGIN_DIR) / ".." / "lib" / "libguidegraph.so";
  try {
    registry.loadPlugin(runtime);
    FAIL();
  } catch (const Error& e) {
    EXPECT_THAT(std::string(e.what()),
                HasSubstr("not a guidegraph plugin (no exported guidegraphRegisterPlugin)"));
  }
}

TEST_F(GraphTest, PluginPassesRenderLikeLinkedOnes) {
  PassRegistry plugins;
  plugins.loadPluginFolder(GUIDEGRAPH_TEST_PLUGIN_DIR);
  GraphDesc desc = GraphDesc::load(sourceDir() / "graphs" / "pattern.json");
  GraphOptions options;
  options.width = 24;
  options.height = 16;
  Graph fromPlugins(device, plugins, *shaders, desc, options);
  Graph linked(device, registry, *shaders, desc, options);
  for (int i = 0; i < 4; ++i) {
    fromPlugins.execute();
    linked.execute();
  }
  EXPECT_EQ(readTexture(device, fromPlugins.texture("tonemap.output")),
            readTexture(device, linked.texture("tonemap.output")));
}

struct CommandResult {
  int code;
  std::string output;  // stdout and stderr together
};

CommandResult runCli(const std::string& args, bool prefixBinary = true) {
  std::string command =
      (prefixBinary ? std::string(GUIDEGRAPH_TEST_CLI) + " " : "") + args + " 2>&1";
  CommandResult result{-1, ""};
  FILE* pipe = popen(command.c_str(), "r");
  if (!pipe) return result;
  std::array<char, 4096> buffer;
  size_t n;
  while ((n = fread(buffer.data(), 1, buffer.size(), pipe)) > 0)
    result.output.append(buffer.data(), n);
  int status = pclose(pipe);
  result.code = WIFEXITED(status) ? WEXITSTATUS(status) : -1;
  return result;
}

TEST(Cli, PassesListsEveryPass) {
  CommandResult r = runCli("passes");
  EXPECT_EQ(r.code, 0) << r.output;
  for (const char* type : {"ToneMap", "Accumulate", "TestPattern"})
    EXPECT_THAT(r.output, HasSubstr(type));
}

TEST(Cli, RenderWithValidationWritesOutputsAndTimings) {
  auto out = tempDir("cli-render");
  CommandResult r = runCli(
      "render --graph " + (sourceDir() / "graphs/pattern.json").string() +
      " --frames 3 --size 32x16 --validate --save-every 2 --param tonemap.exposure=1 --out " +
      out.string());
  EXPECT_EQ(r.code, 0) << r.output;
  EXPECT_TRUE(std::filesystem::exists(out / "tonemap.output.png"));
  EXPECT_TRUE(std::filesystem::exists(out / "accumulate.output.exr"));
  EXPECT_TRUE(std::filesystem::exists(out / "tonemap.output.1.png"));
  std::ifstream timings(out / "timings.json");
  Json j = Json::parse(timings);
  EXPECT_EQ(j["frames"], 3);
  EXPECT_EQ(j["passes"].size(), 3u);
  EXPECT_GT(j["passes"][0]["median_ms"].get<double>(), 0.0);
}

TEST(Cli, GraphPrintsOrderMemoryAndDot) {
  std::string graph = (sourceDir() / "graphs/pattern.json").string();
  CommandResult r = runCli("graph " + graph);
  EXPECT_EQ(r.code, 0) << r.output;
  EXPECT_THAT(r.output, HasSubstr("order: source accumulate tonemap"));
  EXPECT_THAT(r.output, HasSubstr("MiB without aliasing"));
  CommandResult d = runCli("graph " + graph + " --dot");
  EXPECT_EQ(d.code, 0);
  EXPECT_THAT(d.output, HasSubstr("digraph \"pattern\""));
}

TEST(Cli, BadGraphExitsNonZeroNamingFileAndPath) {
  auto file = tempDir("cli-bad") / "bad.json";
  std::ofstream(file)
      << R"({"passes": {"t": {"type": "ToneMap", "params": {"exposure": "high"}}}, "outputs": ["t.output"]})";
  CommandResult r = runCli("graph " + file.string());
  EXPECT_EQ(r.code, 1);
  EXPECT_THAT(r.output, HasSubstr("guidegraph: " + file.string() +
                                  ": passes.t.params.exposure: expected a number"));
  // One line, no crash.
  EXPECT_EQ(std::count(r.output.begin(), r.output.end(), '\n'), 1) << r.output;
}

TEST(Cli, BadUsageAndBadValuesExitNonZero) {
  EXPECT_EQ(runCli("").code, 2);
  EXPECT_EQ(runCli("frobnicate").code, 2);
  EXPECT_EQ(runCli("render").code, 2);  // --graph is required
  CommandResult size =
      runCli("render --graph " + (sourceDir() / "graphs/pattern.json").string() + " --size 12");
  EXPECT_EQ(size.code, 1);
  EXPECT_THAT(size.output, HasSubstr("--size '12': expected WxH"));
  CommandResult param = runCli("render --graph " + (sourceDir() / "graphs/pattern.json").string() +
                               " --param nope.x=1");
  EXPECT_EQ(param.code, 1);
  EXPECT_THAT(param.output, HasSubstr("no pass named 'nope'"));
  CommandResult missing = runCli("render --graph /nonexistent.json");
  EXPECT_EQ(missing.code, 1);
  EXPECT_THAT(missing.output, HasSubstr("/nonexistent.json: cannot open graph file"));
  CommandResult plugin = runCli("passes --plugin /nonexistent.so");
  EXPECT_EQ(plugin.code, 1);
  EXPECT_THAT(plugin.output, HasSubstr("/nonexistent.so: plugin file not found"));
}

TEST(Cli, BadSceneInputExitsNonZeroNamingTheFile) {
  std::string graph = (sourceDir() / "graphs/pt.json").string();
  CommandResult missing = runCli("render --graph " + graph + " --scene /nonexistent/scene.gltf");
  EXPECT_EQ(missing.code, 1);
  EXPECT_THAT(missing.output, HasSubstr("/nonexistent/scene.gltf"));
  auto dir = tempDir("cli-scene");
  std::ofstream(dir / "broken.gltf")
      << "{ \"asset\": { \"version\": \"2.0\" }, \"meshes\": [ { \"primitives\": [ { "
         "\"attributes\": { \"POSITION\": 7 } } ] } ] }";
  CommandResult broken =
      runCli("render --graph " + graph + " --scene " + (dir / "broken.gltf").string());
  EXPECT_EQ(broken.code, 1);
  EXPECT_THAT(broken.output, HasSubstr((dir / "broken.gltf").string()));
  std::ofstream(dir / "bad.scene.json") << R"({"gltf": "missing.glb", "sun": {"direction": "up"}})";
  CommandResult bad =
      runCli("render --graph " + graph + " --scene " + (dir / "bad.scene.json").string());
  EXPECT_EQ(bad.code, 1);
  EXPECT_THAT(bad.output, HasSubstr("bad.scene.json"));
  for (const CommandResult* r : {&missing, &broken, &bad}) {
    EXPECT_EQ(std::count(r->output.begin(), r->output.end(), '\n'), 1) << r->output;
  }
}

TEST(Cli, ReferenceWritesAnExrOfTheAccumulatedImage) {
  auto file = tempDir("cli-reference") / "ref.exr";
  CommandResult r = runCli("reference --scene " +
                           (sourceDir() / "samples/scenes/cornell-box.scene.json").string() +
                           " --spp 4 --size 16x16 --validate --out " + file.string());
  EXPECT_EQ(r.code, 0) << r.output;
  Image image = loadImage(file);
  EXPECT_EQ(image.width, 16u);
  double sum = 0;
  for (float v : image.pixels) sum += v;
  EXPECT_GT(sum, 0.0);
}

TEST(Cli, CompareOfAnImageWithItselfIsZeroAndBadInputFails) {
  auto dir = tempDir("cli-compare");
  Image a{8, 4, 4, std::vector<float>(8 * 4 * 4, 0.25f)};
  Image b{6, 4, 4, std::vector<float>(6 * 4 * 4, 0.25f)};
  saveImage(dir / "a.exr", a);
  saveImage(dir / "b.exr", b);
  std::string aFile = (dir / "a.exr").string();
  for (const char* metric : {"flip", "hdrflip", "relmse", "mse"}) {
    CommandResult same = runCli("compare " + aFile + " " + aFile + " --metric " + metric);
    EXPECT_EQ(same.code, 0) << same.output;
    EXPECT_EQ(std::stod(same.output), 0.0) << metric;
  }
  CommandResult size = runCli("compare " + aFile + " " + (dir / "b.exr").string());
  EXPECT_EQ(size.code, 1);
  EXPECT_THAT(size.output, HasSubstr("b.exr"));
  CommandResult missing = runCli("compare " + aFile + " /nonexistent.exr");
  EXPECT_EQ(missing.code, 1);
  EXPECT_THAT(missing.output, HasSubstr("/nonexistent.exr"));
}

TEST(Cli, BenchQualityWritesTablesCsvImagesAndPlots) {
  auto dir = tempDir("cli-bench-quality");
  std::ofstream(dir / "tiny.json")
      << R"({"name": "tiny", "size": [16, 8], "referenceSpp": 4, "warmup": 1,
      "frames": 3, "movingFrames": 2, "fps": 2, "scenes": ["cornell-box", "sponza"],
      "configs": [{"name": "pt", "graph": "pt.json", "output": "trace.color"},
                  {"name": "short", "graph": "pt.json", "output": "trace.color", "params": ["trace.maxBounces=1"]}]})";
  CommandResult r =
      runCli("GUIDEGRAPH_REFERENCE_DIR=" + (dir / "refs").string() + " " +
                 std::string(GUIDEGRAPH_TEST_CLI) + " bench-quality " +
                 (dir / "tiny.json").string() + " --validate --out " + (dir / "out").string(),
             /*prefixBinary=*/false);
  ASSERT_EQ(r.code, 0) << r.output;
  EXPECT_THAT(r.output, HasSubstr("| pt |"));
  EXPECT_THAT(r.output, HasSubstr("| short |"));
  for (const char* file : {"tiny.md", "tiny.csv", "tiny-cornell-box.png", "tiny-sponza.png",
                           "tiny-error-vs-time.png", "tiny-error-over-frames.png"}) {
    EXPECT_TRUE(std::filesystem::exists(dir / "out" / file)) << file;
  }
  std::ifstream csv(dir / "out" / "tiny.csv");
  std::string line;
  int frames = 0, moving = 0;
  while (std::getline(csv, line)) {
    frames += line.rfind("frame,", 0) == 0;
    moving += line.find(",moving,") != std::string::npos;
  }
  EXPECT_EQ(frames, 2 * 2 * 3 + 2 * 2);  // static frames of both scenes, moving ones of Sponza
  EXPECT_EQ(moving, 2 * 2);
  // One reference per scene, plus one per moving frame of Sponza after the first, whose camera
  // time 0 is the static reference's very inputs: the cache hands that one back.
  size_t references = 0;
  for (const auto& e : std::filesystem::directory_iterator(dir / "refs"))
    references += e.path().extension() == ".exr";
  EXPECT_EQ(references, 1u + 1u + 1u);
}

// A light change and a crop placed where the second configuration removes the most error:
// the table, the rows in the CSV, the crop and the plot; and a scene without a sun refused by
// name.
TEST(Cli, BenchQualityLightChangeAndAutoCrop) {
  auto dir = tempDir("cli-bench-light");
  std::ofstream(dir / "light.json")
      << R"({"name": "light", "size": [16, 8], "referenceSpp": 4, "warmup": 1, "trainFrames": 2,
      "frames": 2, "movingFrames": 0, "scenes": ["glossy-floor"], "autoCrop": [4, 4],
      "configs": [{"name": "pt", "graph": "pt.json", "output": "trace.color"},
                  {"name": "pg", "graph": "pg.json", "output": "trace.color"}],
      "lightChange": {"scene": "glossy-floor", "to": "glossy-floor-sun-moved", "frames": 4,
                      "settledFrames": 1, "runs": 2}})";
  std::string prefix = "GUIDEGRAPH_REFERENCE_DIR=" + (dir / "refs").string() + " " +
                       std::string(GUIDEGRAPH_TEST_CLI) + " bench-quality ";
  CommandResult r =
      runCli(prefix + (dir / "light.json").string() + " --validate --out " + (dir / "out").string(),
             /*prefixBinary=*/false);
  ASSERT_EQ(r.code, 0) << r.output;
  EXPECT_THAT(r.output, HasSubstr("## Light change: glossy-floor to glossy-floor-sun-moved"));
  EXPECT_THAT(r.output, HasSubstr("placed where pg removes the most error of pt"));
  EXPECT_THAT(r.output, HasSubstr("the mean of 2 run(s)"));
  EXPECT_THAT(r.output, HasSubstr("| a fresh start settles after | excess error (frames) |"));
  EXPECT_THAT(r.output, HasSubstr("| lit pixels 1 spp |"));
  // Equal time: the fastest configuration (pt or pg: at 16x8 their times are close) spends all
  // its scored frames (2), the other no more.
  size_t table = r.output.find("| config | frame ms |");
  ASSERT_NE(table, std::string::npos);
  std::vector<int> equalTimeSpp;
  for (const char* config : {"\n| pt | ", "\n| pg | "}) {
    size_t row = r.output.find(config, table);
    ASSERT_NE(row, std::string::npos) << config;
    std::vector<std::string> cells;
    std::stringstream rowStream(r.output.substr(row + 1, r.output.find('\n', row + 1) - row - 1));
    for (std::string cell; std::getline(rowStream, cell, '|');) cells.push_back(cell);
    ASSERT_GT(cells.size(), 10u);
    equalTimeSpp.push_back(std::stoi(cells[10]));  // spp at equal time
  }
  EXPECT_EQ(std::max(equalTimeSpp[0], equalTimeSpp[1]), 2);
  for (const char* file : {"light-glossy-floor-crop.png", "light-light-change.png"})
    EXPECT_TRUE(std::filesystem::exists(dir / "out" / file)) << file;
  std::ifstream csv(dir / "out" / "light.csv");
  std::string line;
  int changes = 0;
  // The mean of one scored frame is that frame: the warm-up and training frames are not in it.
  std::map<std::string, std::string> relMseOf;  // "frame,pg" / "accumulated,pg": column 10
  while (std::getline(csv, line)) {
    changes += line.rfind("light-change,", 0) == 0;
    std::vector<std::string> cells;
    std::stringstream cellStream(line);
    for (std::string cell; std::getline(cellStream, cell, ',');) cells.push_back(cell);
    if (cells.size() == 12 && cells[1] == "glossy-floor" && cells[4] == "0")
      relMseOf[cells[0] + "," + cells[2]] = cells[10];
  }
  EXPECT_EQ(changes, 2 * 4);
  for (const char* config : {"pt", "pg"}) {
    ASSERT_TRUE(relMseOf.count(std::string("frame,") + config)) << config;
    EXPECT_NEAR(std::stod(relMseOf[std::string("accumulated,") + config]),
                std::stod(relMseOf[std::string("frame,") + config]),
                1e-4 * std::stod(relMseOf[std::string("frame,") + config]))
        << config;
  }

  std::ofstream(dir / "nosun.json")
      << R"({"name": "nosun", "size": [16, 8], "referenceSpp": 4, "scenes": [],
      "configs": [{"name": "pt", "graph": "pt.json"}],
      "lightChange": {"scene": "cornell-box", "to": "cornell-box"}})";
  CommandResult bad =
      runCli(prefix + (dir / "nosun.json").string() + " --out " + (dir / "out2").string(),
             /*prefixBinary=*/false);
  EXPECT_EQ(bad.code, 1);
  EXPECT_THAT(bad.output, HasSubstr("need a sun"));

  std::ofstream(dir / "noruns.json") << R"({"name": "noruns", "size": [16, 8], "scenes": [],
      "configs": [{"name": "pt", "graph": "pt.json"}],
      "lightChange": {"scene": "glossy-floor", "to": "glossy-floor-sun-moved", "runs": 0}})";
  CommandResult noRuns =
      runCli(prefix + (dir / "noruns.json").string() + " --out " + (dir / "out3").string(),
             /*prefixBinary=*/false);
  EXPECT_EQ(noRuns.code, 1);
  EXPECT_THAT(noRuns.output, HasSubstr("noruns.json: lightChange: frames must be at least 4"));
  EXPECT_THAT(noRuns.output, HasSubstr("runs within 1..64"));
}

TEST(Cli, DeviceSelectionErrorsAreClear) {
  CommandResult r =
      runCli("graph " + (sourceDir() / "graphs/pattern.json").string() + " --device 99");
  EXPECT_EQ(r.code, 1);
  EXPECT_THAT(r.output, HasSubstr("expected auto, gpu, lavapipe or a device index"));
}

}  // namespace
}  // namespace guidegraph::test
