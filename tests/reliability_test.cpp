// Issue 13: the guidegraph command and the graph parser under bad input, interruption and
// reused output folders. Every error exits non-zero naming the file (or flag) and the cause;
// an interrupted render never leaves a truncated file under an output's name.
#include <fcntl.h>
#include <signal.h>
#include <sys/wait.h>
#include <unistd.h>

#include <array>
#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <fstream>
#include <random>
#include <thread>

#include "guidegraph/image_io.h"
#include "scene/test_util.h"
#include "test_common.h"

namespace guidegraph::test {
namespace {

using ::testing::HasSubstr;
using ::testing::Not;

struct CommandResult {
  int code;
  std::string output;  // stdout and stderr together
};

CommandResult runCli(const std::string& args) {
  std::string command = std::string(GUIDEGRAPH_TEST_CLI) + " " + args + " 2>&1";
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

std::string graphFile(const char* name) {
  return (sourceDir() / "graphs" / name).string();
}

std::string errorOf(const std::string& json, const std::string& file = "g.json") {
  try {
    GraphDesc::parse(json, file);
  } catch (const Error& e) {
    return e.what();
  }
  return "";
}

std::string nested(size_t depth) {
  return std::string(depth, '[') + std::string(depth, ']');
}

// --- graph JSON ---------------------------------------------------------------------------

TEST(GraphLimits, DeepNestingAnywhereIsRefusedBeforeTheParserRecurses) {
  // 47,000 levels crashed GraphDesc::parse; in a description, a parameter or at the top.
  for (const std::string& json :
       {R"({"description": )" + nested(50000) + R"(, "passes": {}})",
        R"({"passes": {"t": {"type": "ToneMap", "params": {"exposure": )" + nested(50000) + "}}}}",
        std::string(50000, '{')}) {
    std::string e = errorOf(json);
    EXPECT_THAT(e, HasSubstr("g.json:1:"));
    EXPECT_THAT(e, HasSubstr("JSON nesting deeper than 128 levels"));
  }
  // Brackets inside strings are text, not nesting.
  EXPECT_THAT(errorOf(R"({"description": ")" + std::string(100000, '[') + R"(", "passes": 1})"),
              HasSubstr("g.json: passes: expected a non-empty object"));
  // 128 levels are accepted (the description's type is not checked).
  EXPECT_THAT(errorOf(R"({"description": )" + nested(127) + R"(, "passes": 1})"),
              HasSubstr("g.json: passes: expected a non-empty object"));
}

TEST(GraphLimits, NumbersOutOfRangeNameTheFileAndPosition) {
  std::string e = errorOf(
      "{\n  \"passes\": {\"t\": {\"type\": \"ToneMap\", \"params\": "
      "{\"exposure\": 1e999}}}}");
  EXPECT_THAT(e, HasSubstr("g.json:2:62: JSON number overflow parsing '1e999'"));
  EXPECT_THAT(e, Not(HasSubstr("[json.exception")));
  EXPECT_THAT(errorOf(R"({"passes": {"t": {"type": "ToneMap", "params": {"exposure": -1e400}}}})"),
              HasSubstr("g.json:1:"));
}

TEST(GraphLimits, DuplicateKeysAreNamedWithTheirFullPath) {
  EXPECT_THAT(
      errorOf(
          R"({"passes": {"t": {"type": "ToneMap", "params": {"exposure": 1, "exposure": 2}}}})"),
      HasSubstr("g.json: passes.t.params.exposure: duplicate name"));
  EXPECT_THAT(errorOf(R"({"passes": {"t": {"type": "ToneMap"}}, "edges": [{"a": 1, "a": 2}]})"),
              HasSubstr("g.json: edges[0].a: duplicate name"));
  // Equal keys in different objects are fine.
  EXPECT_THAT(
      errorOf(R"({"passes": {"a": {"type": "T"}, "b": {"type": "T"}}, "outputs": ["a.x"]})"),
      Not(HasSubstr("duplicate")));
}

TEST_F(GraphTest, FrameSizeOverTheDeviceIsRefusedBeforeAllocating) {
  // 16384x16384 rgba32f is 4 GiB, over lavapipe's 2 GiB allocation limit and heap (a large
  // GPU may allow it: then only the side limit below is tested).
  std::string e;
  const uint64_t bytes = uint64_t(16384) * 16384 * 16;
  const bool allowed = bytes <= device.maxAllocationBytes() && !device.isSoftware();
  if (allowed) {
    std::printf("skipping the 4 GiB case: %s allows it\n", device.name().c_str());
  } else {
    try {
      makeGraph(R"({"passes": {"p": {"type": "TestPattern"}}, "outputs": ["p.color"]})", 16384,
                16384, "big.json");
    } catch (const Error& error) {
      e = error.what();
    }
  }
  if (!allowed) {
    EXPECT_THAT(e, HasSubstr("big.json: frame size 16384x16384: texture 'p.color'"));
    EXPECT_THAT(e, HasSubstr("MiB"));
    EXPECT_THAT(e, Not(HasSubstr("vkBindImageMemory")));
  }
  // Over the device's image side limit.
  uint32_t side = device.properties().limits.maxImageDimension2D + 1;
  e.clear();
  try {
    makeGraph(R"({"passes": {"p": {"type": "TestPattern"}}, "outputs": ["p.color"]})", side, 1,
              "wide.json");
  } catch (const Error& error) {
    e = error.what();
  }
  EXPECT_THAT(e, HasSubstr("wide.json: frame size " + std::to_string(side) + "x1: texture"));
  EXPECT_THAT(e, HasSubstr("maxImageDimension2D"));
}

// At the side limit itself the graph builds and runs (issue 31: limits at the limit too).
TEST_F(GraphTest, FrameSizeAtTheDeviceSideLimitIsAccepted) {
  uint32_t side = device.properties().limits.maxImageDimension2D;
  auto graph = makeGraph(R"({"passes": {"p": {"type": "TestPattern"}}, "outputs": ["p.color"]})",
                         side, 1, "wide.json");
  graph->execute();
  EXPECT_EQ(graph->texture("p.color").width, side);
}

// --- command-line values -----------------------------------------------------------------

TEST(CliErrors, FlagValuesAreNamedWithWhatWasExpected) {
  std::string pattern = graphFile("pattern.json");
  CommandResult frames = runCli("render --graph " + pattern + " --frames 0");
  EXPECT_EQ(frames.code, 2);
  EXPECT_THAT(frames.output, HasSubstr("--frames: expected a whole number from 1 to 2147483647, "
                                       "got '0'"));
  EXPECT_LT(frames.output.size(), 200u) << frames.output;  // not a 309-digit range
  CommandResult spp = runCli("reference --scene x --out x.exr --spp -3");
  EXPECT_EQ(spp.code, 2);
  EXPECT_THAT(spp.output, HasSubstr("--spp"));

  CommandResult maxFrames =
      runCli("render --graph " + pattern + " --param accumulate.maxFrames=1e30");
  EXPECT_EQ(maxFrames.code, 1);
  EXPECT_THAT(maxFrames.output, HasSubstr("maxFrames"));
  EXPECT_THAT(maxFrames.output, HasSubstr("got 1e+30"));
  EXPECT_THAT(maxFrames.output, Not(HasSubstr("-9223372036854775808")));

  CommandResult nan = runCli("render --graph " + pattern + " --param tonemap.exposure=nan");
  EXPECT_EQ(nan.code, 1);
  EXPECT_THAT(nan.output, HasSubstr("exposure: expected a number in"));
  EXPECT_THAT(nan.output, HasSubstr("got \"nan\""));
  EXPECT_THAT(nan.output, Not(HasSubstr("null")));

  CommandResult out = runCli("render --graph " + pattern + " --out ''");
  EXPECT_EQ(out.code, 1);
  EXPECT_THAT(out.output, HasSubstr("--out '': expected a folder name"));

  CommandResult device = runCli("render --graph " + pattern + " --device 99");
  EXPECT_EQ(device.code, 1);
  EXPECT_THAT(device.output, HasSubstr("--device '99': expected auto, gpu, lavapipe or a device"));
  EXPECT_THAT(device.output, Not(HasSubstr("GUIDEGRAPH_DEVICE")));

  CommandResult typo = runCli("rendr --graph " + pattern);
  EXPECT_EQ(typo.code, 2);
  EXPECT_THAT(typo.output, HasSubstr("unknown command 'rendr', did you mean 'render'?"));
  CommandResult unknown = runCli("frobnicate");
  EXPECT_EQ(unknown.code, 2);
  EXPECT_THAT(unknown.output, HasSubstr("unknown command 'frobnicate' (commands: render,"));

  // bench's guided rows are checked before any scene loads.
  CommandResult guidedParam = runCli("bench --scenes cornell-box --guided pg.json:train.bogus=1");
  EXPECT_EQ(guidedParam.code, 1);
  EXPECT_THAT(guidedParam.output, HasSubstr("--guided 'pg.json:train.bogus=1': "));
  EXPECT_THAT(guidedParam.output, HasSubstr("bogus: unknown parameter"));
  CommandResult guidedFile = runCli("bench --scenes cornell-box --guided ../pt.json");
  EXPECT_EQ(guidedFile.code, 1);
  EXPECT_THAT(guidedFile.output, HasSubstr("--guided '../pt.json': expected a file in graphs/"));

  for (const CommandResult* r : {&maxFrames, &nan, &out, &device, &guidedParam, &guidedFile})
    EXPECT_EQ(std::count(r->output.begin(), r->output.end(), '\n'), 1) << r->output;
}

// Counts are whole numbers in [1, 2147483647] and --fps is in (0, 1e6]: at each bound the
// flag is accepted (the run then fails on the missing graph, after parsing), one past it the
// flag is named.
TEST(CliErrors, CountAndRateFlagsHoldAtTheirLimitsAndOnePast) {
  const std::string missing = " --graph no-such-graph.json";
  for (const char* accepted :
       {"--frames 1", "--frames 2147483647", "--fps 1e6 --animate", "--fps 1e-300 --animate"}) {
    CommandResult r = runCli(std::string("render ") + accepted + missing);
    EXPECT_EQ(r.code, 1) << accepted << ": " << r.output;
    EXPECT_THAT(r.output, HasSubstr("no-such-graph.json")) << accepted;
  }
  for (const char* refused :
       {"--frames 0", "--frames 2147483648", "--fps 0 --animate", "--fps 1000000.0001 --animate"}) {
    CommandResult r = runCli(std::string("render ") + refused + missing);
    EXPECT_EQ(r.code, 2) << refused << ": " << r.output;
    std::string flag = std::string(refused).substr(0, std::string(refused).find(' '));
    EXPECT_THAT(r.output, HasSubstr(flag + ": expected")) << refused;
  }
}

TEST(CliErrors, BadInputFilesExitNonZeroNamingTheFile) {
  auto dir = tempDir("cli-bad-inputs");
  std::ofstream(dir / "deep.json") << "{\"description\": " << nested(47000) << "}";
  std::ofstream(dir / "big.json")
      << R"({"passes": {"t": {"type": "ToneMap", "params": {"exposure": 1e999}}}})";
  for (const char* name : {"deep.json", "big.json"}) {
    std::string file = (dir / name).string();
    CommandResult r = runCli("graph " + file);
    EXPECT_EQ(r.code, 1) << name;
    EXPECT_THAT(r.output, HasSubstr("guidegraph: " + file + ":1:")) << name;
    EXPECT_THAT(r.output, Not(HasSubstr("unexpected error"))) << name;
  }
  // On lavapipe, whose 2 GiB allocation limit 16384x16384 rgba32f exceeds.
  CommandResult size = runCli("render --device lavapipe --graph " + graphFile("pattern.json") +
                              " --size 16384x16384 --out " + (dir / "out").string());
  EXPECT_EQ(size.code, 1);
  EXPECT_THAT(size.output, HasSubstr("pattern.json: frame size 16384x16384:"));
  EXPECT_THAT(size.output, Not(HasSubstr("vkBindImageMemory")));
}

TEST(CliErrors, ReferenceOutProblemsAreFoundBeforeRendering) {
  auto dir = tempDir("cli-reference-out");
  std::string scene = (sourceDir() / "samples/scenes/cornell-box.scene.json").string();
  auto start = std::chrono::steady_clock::now();
  // 1,000,000 spp would take hours: refused at once.
  CommandResult txt =
      runCli("reference --scene " + scene + " --spp 1000000 --out " + (dir / "x.txt").string());
  double seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  EXPECT_EQ(txt.code, 1);
  EXPECT_THAT(txt.output, HasSubstr("x.txt': expected a file name ending in .exr or .png"));
  EXPECT_LT(seconds, 30.0);
  CommandResult folder =
      runCli("reference --scene " + scene + " --spp 1000000 --out " + dir.string());
  EXPECT_EQ(folder.code, 1);
  EXPECT_THAT(folder.output, HasSubstr("is a folder, expected a file name"));
  std::ofstream(dir / "file") << "x";
  CommandResult notFolder =
      runCli("render --graph " + graphFile("pattern.json") + " --out " + (dir / "file").string());
  EXPECT_EQ(notFolder.code, 1);
  EXPECT_THAT(notFolder.output, HasSubstr("exists and is not a folder"));
}

// --- graph --scene --------------------------------------------------------------------------

// The defaults the loader chose reach the user: a glTF without light or camera prints both
// warnings, naming the file.
TEST(CliGraph, PrintsTheScenesWarnings) {
  TempDir dir;
  GltfBuilder b;
  int pos = b.addFloats({0, 0, 0, 1, 0, 0, 0, 1, 0}, "VEC3");
  b.doc()["meshes"] = {{{"primitives", {{{"attributes", {{"POSITION", pos}}}}}}}};
  b.addNode({{"mesh", 0}});
  writeFile(dir / "unlit.gltf", b.str());
  std::string scene = (dir / "unlit.gltf").string();
  CommandResult r = runCli("graph " + (sourceDir() / "graphs/pt.json").string() +
                           " --size 16x16 --scene " + scene);
  EXPECT_EQ(r.code, 0) << r.output;
  EXPECT_THAT(r.output, HasSubstr("guidegraph: warning: " + scene + ": no light"));
  EXPECT_THAT(r.output, HasSubstr("guidegraph: warning: " + scene + ": no usable camera"));
}

TEST(CliGraph, EveryShippedGraphValidatesWithAScene) {
  std::string scene = (sourceDir() / "samples/scenes/cornell-box.scene.json").string();
  int withGBuffer = 0;
  for (const auto& entry : std::filesystem::directory_iterator(sourceDir() / "graphs")) {
    if (entry.path().extension() != ".json") continue;
    std::ifstream in(entry.path());
    std::string text((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
    bool needsScene = text.find("\"GBuffer\"") != std::string::npos ||
                      text.find("\"GuidedPathTrace\"") != std::string::npos;
    withGBuffer += text.find("\"GBuffer\"") != std::string::npos;
    CommandResult r = runCli("graph " + entry.path().string() + " --size 32x16 --validate" +
                             (needsScene ? " --scene " + scene : ""));
    EXPECT_EQ(r.code, 0) << entry.path() << "\n" << r.output;
    EXPECT_THAT(r.output, HasSubstr(": valid")) << entry.path();
  }
  EXPECT_GE(withGBuffer, 1);
  CommandResult missing =
      runCli("graph " + graphFile("pt_svgf.json") + " --scene /nonexistent.scene.json");
  EXPECT_EQ(missing.code, 1);
  EXPECT_THAT(missing.output, HasSubstr("/nonexistent.scene.json"));
}

// --- outputs ---------------------------------------------------------------------------------

Json readJson(const std::filesystem::path& file) {
  std::ifstream in(file);
  return Json::parse(in);
}

TEST(CliOutputs, TimingsRecordTheRunAndStaleOutputsAreListed) {
  auto out = tempDir("cli-timings");
  std::string pattern = graphFile("pattern.json");
  // An earlier run's leftovers: a frame this run will not write, and one it rewrites.
  saveImage(out / "accumulate.output.7.exr", Image{1, 1, 3, {0, 0, 0}});
  saveImage(out / "tonemap.output.png", Image{1, 1, 3, {0, 0, 0}});
  CommandResult r = runCli("render --graph " + pattern + " --frames 2 --size 8x4 --seed 5 " +
                           "--param tonemap.exposure=0.5 --out " + out.string());
  ASSERT_EQ(r.code, 0) << r.output;
  EXPECT_THAT(r.output,
              HasSubstr("warning: 1 file(s) in " + out.string() + " are from an earlier run"));
  EXPECT_THAT(r.output, HasSubstr("accumulate.output.7.exr"));
  EXPECT_THAT(r.output, Not(HasSubstr(": tonemap.output.png")));
  Json timings = readJson(out / "timings.json");
  EXPECT_THAT(timings["command"].get<std::string>(), HasSubstr("render --graph " + pattern));
  EXPECT_EQ(timings["seed"], 5);
  EXPECT_EQ(timings["frames_completed"], 2);
  EXPECT_EQ(timings["param_overrides"], Json::array({"tonemap.exposure=0.5"}));
  EXPECT_EQ(timings["params"]["tonemap"]["exposure"], 0.5);
  EXPECT_EQ(timings["params"]["source"]["pattern"], "noise");
  EXPECT_FALSE(timings["device"].get<std::string>().empty());
  EXPECT_EQ(timings["outputs"],
            Json::array({"accumulate.output.exr", "timings.json", "tonemap.output.png"}));
  // No temporary files remain beside the outputs.
  for (const auto& entry : std::filesystem::directory_iterator(out))
    EXPECT_NE(entry.path().filename().string()[0], '.') << entry.path();
}

TEST(AtomicOutputs, SaveImageReplacesTheFileWholeAndLeavesNoTemporary) {
  auto dir = tempDir("atomic-save");
  saveImage(dir / "a.exr", Image{4, 4, 3, std::vector<float>(48, 0.25f)});
  saveImage(dir / "a.exr", Image{2, 2, 3, std::vector<float>(12, 0.5f)});
  Image back = loadImage(dir / "a.exr");
  EXPECT_EQ(back.width, 2u);
  EXPECT_EQ(back.pixels[0], 0.5f);
  writeFileAtomically(dir / "t.json", "{}\n");
  int files = 0;
  for (const auto& entry : std::filesystem::directory_iterator(dir)) {
    ++files;
    EXPECT_NE(entry.path().filename().string()[0], '.') << entry.path();
  }
  EXPECT_EQ(files, 2);
  // A failed write (a folder where the file should go) leaves nothing either.
  std::filesystem::create_directories(dir / "b.exr");
  EXPECT_THROW(saveImage(dir / "b.exr", Image{1, 1, 3, {0, 0, 0}}), Error);
  for (const auto& entry : std::filesystem::directory_iterator(dir))
    EXPECT_NE(entry.path().filename().string()[0], '.') << entry.path();
}

// Issue 31: a kill at any moment of an atomic write leaves the old file or the new one under
// the target's name, never a torn one. A forked child rewrites the target in a loop,
// alternating two contents, so that most kills land inside a write; the parent kills it with
// SIGKILL after a random delay and compares the target's bytes with both. (The child only
// writes files and exits with _exit; ctest runs each test in its own process, so no other
// thread's locks are copied into it.)
struct KillResult {
  int oldSeen = 0, newSeen = 0, torn = 0, temporariesLeft = 0;
};

// The file's bytes; an EXR's capDate (the time of writing) blanked, so that two writes of the
// same image compare equal.
std::string readBytes(const std::filesystem::path& file) {
  std::ifstream in(file, std::ios::binary);
  std::string bytes((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
  const std::string key("capDate\0string\0", 15);
  size_t at = bytes.find(key);
  if (at != std::string::npos && at + key.size() + 4 <= bytes.size()) {
    uint32_t length = 0;
    std::memcpy(&length, &bytes[at + key.size()], 4);
    size_t from = at + key.size() + 4;
    for (size_t i = from; i < std::min(bytes.size(), from + length); ++i) bytes[i] = '0';
  }
  return bytes;
}

// Runs `write(second)` in a forked child; returns the seconds it took, or -1 if it failed.
template <typename Write>
double timeOneWrite(Write write) {
  auto start = std::chrono::steady_clock::now();
  pid_t child = fork();
  if (child == 0) {
    alarm(30);  // a child that hangs dies, and the test says so
    try {
      write(true);
    } catch (...) {
      _exit(1);
    }
    _exit(0);
  }
  int status = 0;
  waitpid(child, &status, 0);
  if (!WIFEXITED(status) || WEXITSTATUS(status) != 0) return -1.0;
  return std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
}

template <typename Write>
KillResult killDuringWrites(const std::filesystem::path& target, const std::string& oldBytes,
                            const std::string& newBytes, Write write, int trials,
                            double writeSeconds) {
  KillResult result;
  std::mt19937 random(31);
  // From before the first write ends to several writes in.
  std::uniform_real_distribution<double> delay(0.0, 4.0 * writeSeconds);
  for (int t = 0; t < trials; ++t) {
    std::filesystem::remove_all(target.parent_path());
    std::filesystem::create_directories(target.parent_path());
    {
      std::ofstream(target, std::ios::binary) << oldBytes;  // the old file
    }
    pid_t child = fork();
    if (child == 0) {
      alarm(30);  // never outlives the test, whatever happens
      try {
        for (uint64_t i = 0;; ++i) write(i % 2 == 0);  // new, old, new, ...
      } catch (...) {
        _exit(1);
      }
    }
    std::this_thread::sleep_for(std::chrono::duration<double>(delay(random)));
    kill(child, SIGKILL);
    int status = 0;
    waitpid(child, &status, 0);
    std::string bytes = readBytes(target);
    if (bytes == oldBytes)
      ++result.oldSeen;
    else if (bytes == newBytes)
      ++result.newSeen;
    else
      ++result.torn;
    for (const auto& entry : std::filesystem::directory_iterator(target.parent_path()))
      if (entry.path() != target) ++result.temporariesLeft;
  }
  return result;
}

TEST(AtomicOutputs, AKillMidWriteLeavesTheOldFileOrTheNewNeverATornOne) {
  // A forked child has only the forking thread: a library whose worker threads an earlier test
  // in this process started (OpenImageIO's) could wait for them for ever in the child. So the
  // body runs in a fresh process of this binary, where nothing ran before it.
  if (!std::getenv("GUIDEGRAPH_ATOMIC_KILL_BODY")) {
    std::string self = std::filesystem::read_symlink("/proc/self/exe").string();
    CommandResult r{-1, ""};
    FILE* pipe = popen(("GUIDEGRAPH_ATOMIC_KILL_BODY=1 " + self +
                        " --gtest_filter=AtomicOutputs.AKillMidWrite* 2>&1")
                           .c_str(),
                       "r");
    ASSERT_NE(pipe, nullptr);
    char buffer[4096];
    size_t n;
    while ((n = fread(buffer, 1, sizeof buffer, pipe)) > 0) r.output.append(buffer, n);
    int status = pclose(pipe);
    EXPECT_TRUE(WIFEXITED(status) && WEXITSTATUS(status) == 0) << r.output;
    EXPECT_THAT(r.output, HasSubstr("[  PASSED  ] 1 test")) << r.output;
    return;
  }
  auto dir = tempDir("atomic-kill");
  const int trials = 10;
  // writeFileAtomically (timings.json, probes, bench tables): 4 MB, so a write takes a while.
  {
    std::string a(4 << 20, 'a'), b(4 << 20, 'b');
    for (size_t i = 0; i < a.size(); i += 4096) a[i] = b[i] = char('0' + (i / 4096) % 10);
    auto target = dir / "bytes" / "out.json";
    auto write = [&](bool second) { writeFileAtomically(target, second ? b : a); };
    std::filesystem::create_directories(target.parent_path());
    double seconds = timeOneWrite(write);
    ASSERT_GT(seconds, 0.0);
    KillResult r = killDuringWrites(target, a, b, write, trials, seconds);
    EXPECT_EQ(r.torn, 0) << "writeFileAtomically left a torn file";
    // The kills fell on both sides of a rename and inside writes: the test saw what it guards.
    EXPECT_GT(r.oldSeen, 0);
    EXPECT_GT(r.newSeen, 0);
    EXPECT_GT(r.temporariesLeft, 0) << "no kill landed inside a write";
  }
  // saveImage, PNG and EXR: the expected bytes are those of whole files it wrote before.
  for (const char* ext : {".png", ".exr"}) {
    SCOPED_TRACE(ext);
    const uint32_t w = 256, h = 256;
    Image first{w, h, 4, std::vector<float>(size_t(w) * h * 4)};
    Image second = first;
    // Noise, so that the encoders cannot make the files small (and the writes short).
    std::mt19937 noise(7);
    std::uniform_real_distribution<float> unit(0.0f, 1.0f);
    for (size_t i = 0; i < first.pixels.size(); ++i) {
      first.pixels[i] = unit(noise);
      second.pixels[i] = 1.0f - first.pixels[i];
    }
    auto target = dir / "image" / (std::string("out") + ext);
    auto write = [&](bool useSecond) { saveImage(target, useSecond ? second : first); };
    // Reference files, written by a child too (the encoders' threads stay out of this process).
    auto refs = dir / (std::string("refs") + ext);
    std::filesystem::create_directories(refs);
    ASSERT_GT(timeOneWrite([&](bool) {
                saveImage(refs / (std::string("a") + ext), first);
                saveImage(refs / (std::string("b") + ext), second);
              }),
              0.0);
    std::string a = readBytes(refs / (std::string("a") + ext));
    std::string b = readBytes(refs / (std::string("b") + ext));
    ASSERT_GT(a.size(), 200000u);
    ASSERT_TRUE(a != b);
    std::filesystem::create_directories(target.parent_path());
    double seconds = timeOneWrite(write);
    ASSERT_GT(seconds, 0.0);
    ASSERT_TRUE(readBytes(target) == b) << "saveImage writes the same bytes each time";
    KillResult r = killDuringWrites(target, a, b, write, trials, seconds);
    EXPECT_EQ(r.torn, 0) << "saveImage left a torn file";
    EXPECT_GT(r.oldSeen, 0);
    EXPECT_GT(r.newSeen, 0);
    EXPECT_GT(r.temporariesLeft, 0) << "no kill landed inside a write";
  }
}

// Starts a long render with --save-every 1, signals it once frames are being saved, and checks
// it stops after the frame in progress with every file under an output name complete.
void interruptRender(int signal) {
  auto out = tempDir(std::string("cli-signal-") + std::to_string(signal));
  std::string command = std::string(GUIDEGRAPH_TEST_CLI) + " render --graph " +
                        graphFile("pattern.json") +
                        " --frames 100000 --save-every 1 --size 64x64 --out " + out.string();
  pid_t child = fork();
  ASSERT_GE(child, 0);
  if (child == 0) {
    int devnull = ::open("/dev/null", O_WRONLY);
    dup2(devnull, STDOUT_FILENO);
    dup2(devnull, STDERR_FILENO);
    execl("/bin/sh", "sh", "-c", ("exec " + command).c_str(), static_cast<char*>(nullptr));
    _exit(127);
  }
  // Wait until a few frames have been saved (at most 60 s).
  auto deadline = std::chrono::steady_clock::now() + std::chrono::seconds(60);
  while (!std::filesystem::exists(out / "accumulate.output.3.exr") &&
         std::chrono::steady_clock::now() < deadline)
    std::this_thread::sleep_for(std::chrono::milliseconds(20));
  ASSERT_TRUE(std::filesystem::exists(out / "accumulate.output.3.exr"));
  kill(child, signal);
  // It must stop after the frame in progress: well within a minute.
  int status = 0;
  auto stopBy = std::chrono::steady_clock::now() + std::chrono::seconds(60);
  while (waitpid(child, &status, WNOHANG) == 0) {
    if (std::chrono::steady_clock::now() > stopBy) {
      kill(child, SIGKILL);
      waitpid(child, &status, 0);
      FAIL() << "the render did not stop within 60 s of the signal";
    }
    std::this_thread::sleep_for(std::chrono::milliseconds(20));
  }
  ASSERT_TRUE(WIFEXITED(status)) << "killed by the signal instead of stopping";
  EXPECT_EQ(WEXITSTATUS(status), 128 + signal);
  // Final outputs and timings written; every image under an output's name reads whole.
  Json timings = readJson(out / "timings.json");
  int completed = timings["frames_completed"];
  EXPECT_GE(completed, 4);
  EXPECT_LT(completed, 100000);
  EXPECT_EQ(timings["stopped_by"], signal == SIGINT ? "SIGINT" : "SIGTERM");
  int images = 0;
  for (const auto& entry : std::filesystem::directory_iterator(out)) {
    std::string name = entry.path().filename().string();
    EXPECT_NE(name[0], '.') << "temporary left: " << name;
    if (entry.path().extension() != ".exr" && entry.path().extension() != ".png") continue;
    ++images;
    Image image = loadImage(entry.path());  // throws on a truncated file
    EXPECT_EQ(image.width, 64u) << name;
  }
  // One .exr and .png per completed frame, plus the final pair.
  EXPECT_EQ(images, 2 * completed + 2);
  EXPECT_TRUE(std::filesystem::exists(out / "accumulate.output.exr"));
  EXPECT_TRUE(std::filesystem::exists(
      out / ("accumulate.output." + std::to_string(completed - 1) + ".exr")));
}

TEST(CliOutputs, SigintStopsAfterTheCurrentFrameWritingWhatIsComplete) {
  interruptRender(SIGINT);
}

TEST(CliOutputs, SigtermStopsAfterTheCurrentFrameWritingWhatIsComplete) {
  interruptRender(SIGTERM);
}

}  // namespace
}  // namespace guidegraph::test
