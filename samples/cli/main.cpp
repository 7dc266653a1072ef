// guidegraph: render graphs, validate them, list passes. Exit 0 on success, otherwise a
// one-line reason on stderr and a non-zero code (1 for errors, 2 for bad usage).
#include <unistd.h>

#include <CLI/CLI.hpp>
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <exception>
#include <filesystem>
#include <string>
#include <vector>

#include "commands.h"
#include "compare.h"
#include "flicker_bench.h"
#include "graph_test.h"
#include "guidegraph/error.h"
#include "peer_export.h"
#include "reference_cache.h"

namespace {

// --frames, --spp: a whole number; the message says so instead of CLI11's double range.
const CLI::Validator kCount(
    [](std::string& text) -> std::string {
      bool digits = !text.empty() && text.size() <= 10 &&
                    text.find_first_not_of("0123456789") == std::string::npos;
      if (!digits || std::stoull(text) < 1 || std::stoull(text) > 2147483647ull)
        return "expected a whole number from 1 to 2147483647, got '" + text + "'";
      return "";
    },
    "INT in [1, 2147483647]");

const CLI::Validator kPositive(
    [](std::string& text) -> std::string {
      try {
        size_t used = 0;
        double v = std::stod(text, &used);
        if (used == text.size() && std::isfinite(v) && v > 0.0 && v <= 1e6) return "";
      } catch (const std::exception&) {
      }
      return "expected a number in (0, 1e6], got '" + text + "'";
    },
    "NUMBER > 0");

// Levenshtein distance, for "did you mean" on a mistyped command.
size_t editDistance(const std::string& a, const std::string& b) {
  std::vector<size_t> row(b.size() + 1);
  for (size_t j = 0; j <= b.size(); ++j) row[j] = j;
  for (size_t i = 1; i <= a.size(); ++i) {
    size_t diagonal = row[0];
    row[0] = i;
    for (size_t j = 1; j <= b.size(); ++j) {
      size_t up = row[j];
      row[j] = std::min({row[j] + 1, row[j - 1] + 1, diagonal + (a[i - 1] != b[j - 1])});
      diagonal = up;
    }
  }
  return row[b.size()];
}

}  // namespace

int main(int argc, char** argv) {
  using namespace guidegraph::cli;
  CLI::App app{"guidegraph: render graphs with real-time path guiding on Vulkan"};
  app.require_subcommand(1);
  CommonOptions common;
  auto addCommon = [&](CLI::App* cmd) {
    cmd->add_option("--plugin", common.plugins, "load a pass plugin (.so); repeatable");
    cmd->add_option("--plugin-dir", common.pluginDirs, "load every plugin in a folder; repeatable");
    cmd->add_flag("--validate", common.validate,
                  "enable Vulkan validation; any message makes the command fail");
    cmd->add_option("--device", common.device, "auto, gpu, lavapipe or a device index");
    cmd->add_option("--tracing", common.tracing,
                    "auto (ray queries on a GPU that has them, else the BVH), bvh or ray-query");
  };

  RenderOptions render;
  CLI::App* renderCmd = app.add_subcommand("render", "render frames of a graph to image files");
  addCommon(renderCmd);
  renderCmd->add_option("--graph", render.graph, "graph JSON file")->required();
  renderCmd->add_option("--scene", render.scene, "scene: .scene.json, .gltf or .glb");
  renderCmd->add_flag("--animate", render.animate, "move the camera along the scene's camera path");
  renderCmd->add_option("--fps", render.fps, "frames per second of scene time with --animate")
      ->check(kPositive);
  renderCmd->add_option("--frames", render.frames, "frames to render")->check(kCount);
  renderCmd->add_option("--size", render.size, "image size WxH");
  renderCmd->add_option("--seed", render.seed, "random seed");
  renderCmd->add_option("--out", render.out, "output folder");
  renderCmd->add_option("--param", render.params, "override pass.name=value; repeatable");
  renderCmd->add_option("--save-every", render.saveEvery, "also save outputs every K frames");

  RenderOptions reference;
  std::string referenceFile;
  CLI::App* referenceCmd = app.add_subcommand(
      "reference", "render a converged reference image (accumulated path tracing)");
  addCommon(referenceCmd);
  referenceCmd->add_option("--scene", reference.scene, "scene file")->required();
  referenceCmd->add_option("--spp", reference.frames, "samples per pixel (frames accumulated)")
      ->check(kCount);
  referenceCmd->add_option("--size", reference.size, "image size WxH");
  referenceCmd->add_option("--seed", reference.seed, "random seed");
  referenceCmd->add_option("--param", reference.params, "override pass.name=value; repeatable");
  referenceCmd->add_option("--out", referenceFile, "output .exr file")->required();
  reference.frames = 1024;

  BenchOptions bench;
  CLI::App* benchCmd = app.add_subcommand("bench", "measure the path tracer per scene and size");
  addCommon(benchCmd);
  benchCmd->add_option("--scenes", bench.scenes, "comma-separated scene names in --scene-dir");
  benchCmd->add_option("--scene-dir", bench.sceneDir, "folder of <name>.scene.json files");
  benchCmd->add_option("--sizes", bench.sizes, "comma-separated WxH sizes");
  benchCmd->add_option("--warmup", bench.warmup, "untimed frames first");
  benchCmd->add_option("--frames", bench.frames, "timed frames (the median is reported)")
      ->check(kCount);
  benchCmd->add_option("--out", bench.out,
                       "output path without extension (.md, .csv; default "
                       "docs/results/pt-performance, with --peer docs/results/performance)");
  benchCmd->add_flag("!--no-guiding", bench.guiding, "skip timing guided graphs against pt.json");
  benchCmd
      ->add_option("--guided", bench.guided,
                   "guided graphs to time against pt.json, a row each: a file in graphs/, "
                   "optionally with overrides (pg.json:train.rule=paper,train.window=5); "
                   "repeatable")
      ->capture_default_str();
  benchCmd
      ->add_option("--peer", bench.peer,
                   "also render each scene with a peer renderer (mitsuba: Mitsuba 3 from .venv) "
                   "and write docs/results/performance.md")
      ->check(CLI::IsMember({"mitsuba"}));
  benchCmd->add_option("--peer-spp", bench.peerSpp, "samples per pixel of each peer render")
      ->check(kCount);
  benchCmd->add_option("--peer-renders", bench.peerRenders, "timed peer renders (median)")
      ->check(kCount);

  std::string exportScene, exportFormat = "mitsuba", exportOut;
  CLI::App* exportCmd = app.add_subcommand(
      "export-scene", "write a loaded scene for a peer renderer (PLY meshes + scene.json)");
  exportCmd->add_option("--scene", exportScene, "scene: .scene.json, .gltf or .glb")->required();
  exportCmd->add_option("--format", exportFormat, "mitsuba (read by scripts/mitsuba_peer.py)")
      ->check(CLI::IsMember({"mitsuba"}));
  exportCmd->add_option("--out", exportOut, "output folder (replaced)")->required();

  std::string compareRef, compareTest, compareMetric = "flip", compareMap;
  CLI::App* compareCmd =
      app.add_subcommand("compare", "print the mean error of TEST against REF (ErrorMeasure pass)");
  addCommon(compareCmd);
  compareCmd->add_option("reference", compareRef, "reference image (EXR linear, PNG sRGB)")
      ->required();
  compareCmd->add_option("test", compareTest, "test image of the same size")->required();
  compareCmd->add_option("--metric", compareMetric, "flip, hdrflip, relmse or mse");
  compareCmd->add_option("--map", compareMap, "also write the error map as PNG");

  std::string qualitySpec, qualityOut = "docs/results";
  CLI::App* qualityCmd = app.add_subcommand(
      "bench-quality", "accuracy against time: errors vs references, equal time, plots");
  addCommon(qualityCmd);
  qualityCmd->add_option("spec", qualitySpec, "bench spec JSON (samples/bench/*.json)")->required();
  qualityCmd->add_option("--out", qualityOut, "folder for <name>.md, .csv and .png");

  std::string ceilingSpec, ceilingOut = "docs/results";
  CLI::App* ceilingCmd = app.add_subcommand(
      "bench-ceiling", "guiding ceilings: the variance each model could remove vs online training");
  addCommon(ceilingCmd);
  ceilingCmd->add_option("spec", ceilingSpec, "ceiling spec JSON (samples/bench/ceiling.json)")
      ->required();
  ceilingCmd->add_option("--out", ceilingOut,
                         "folder for NAME.md and NAME.csv (NAME: the spec's name)");

  FlickerOptions flicker;
  CLI::App* flickerCmd = app.add_subcommand(
      "bench-flicker", "SVGF: temporal stability, error vs reference and cost per stage");
  addCommon(flickerCmd);
  flickerCmd->add_option("--graphs", flicker.graphs, "comma-separated graphs (names in graphs/)");
  flickerCmd->add_option("--scenes", flicker.scenes, "comma-separated scene names");
  flickerCmd->add_option("--size", flicker.size, "image size WxH");
  flickerCmd->add_option("--frames", flicker.frames, "frames per graph")->check(kCount);
  flickerCmd->add_option("--reference-spp", flicker.referenceSpp, "samples of the references");
  flickerCmd->add_option("--out", flicker.out, "folder for flicker.md, .csv and .png");

  TestOptions test;
  CLI::App* testCmd = app.add_subcommand(
      "test", "graph regression tests: render a manifest's cases and judge them against goldens");
  addCommon(testCmd);
  testCmd->add_option("manifest", test.manifest, "test manifest JSON (docs/testing.md)")
      ->required();
  testCmd->add_flag("--update", test.update, "render and write the goldens instead of testing");
  testCmd->add_option("--junit", test.junit, "also write JUnit XML to this file");
  testCmd->add_option("--report", test.report, "also write report.md and PNGs to this folder");
  testCmd->add_option("--filter", test.filter, "only the cases whose names match (* and ?)");
  testCmd->add_option("--seed-base", test.seedBase, "first seed of statistical renders (all cases)")
      ->check(CLI::Range(int64_t(0), int64_t(2147483647)));
  testCmd
      ->add_option("--repeat", test.repeat,
                   "measure the verdict: test each case N times on fresh seed bases")
      ->check(CLI::Range(1u, 100000u));
  testCmd->add_option("--param", test.params,
                      "measure the verdict: override pass.name=value in every case; repeatable");

  std::string graphFile, graphSize = "320x180";
  bool dot = false;
  CLI::App* graphCmd = app.add_subcommand("graph", "validate a graph and print its compiled form");
  addCommon(graphCmd);
  graphCmd->add_option("graph", graphFile, "graph JSON file")->required();
  graphCmd->add_option("--size", graphSize, "frame size WxH used for memory figures");
  graphCmd->add_flag("--dot", dot, "print Graphviz DOT instead");
  std::string graphScene;
  graphCmd->add_option("--scene", graphScene,
                       "scene to compile against (graphs with a GBuffer need one)");

  // `guidegraph view ...` runs guidegraph-view (docs/viewer.md) from the same folder.
  CLI::App* viewCmd = app.add_subcommand(
      "view", "open the interactive viewer: view --scene S --graph G (docs/viewer.md)");
  viewCmd->prefix_command();

  bool markdown = false;
  CLI::App* passesCmd = app.add_subcommand("passes", "list registered passes");
  addCommon(passesCmd);
  passesCmd->add_flag("--markdown", markdown, "print the Markdown pass reference");
  std::string jsonSchema;
  passesCmd
      ->add_option("--json-schema", jsonSchema,
                   "print the JSON Schema of graph files (graph) or scene descriptions (scene)")
      ->check(CLI::IsMember({"graph", "scene"}));

  // A mistyped command: name it and the closest one, rather than CLI11's generic message.
  std::string names, closest;
  size_t best = ~size_t(0);
  for (const CLI::App* cmd : app.get_subcommands([](CLI::App*) { return true; })) {
    names += (names.empty() ? "" : ", ") + cmd->get_name();
    if (argc > 1) {
      size_t d = editDistance(argv[1], cmd->get_name());
      if (d < best) best = d, closest = cmd->get_name();
    }
  }
  if (argc > 1 && argv[1][0] != '-' && best != 0) {
    std::string typed = argv[1];
    std::fprintf(stderr, "guidegraph: unknown command '%s'%s (commands: %s)\n", typed.c_str(),
                 best <= 2 ? (", did you mean '" + closest + "'?").c_str() : "", names.c_str());
    return 2;
  }
  try {
    app.parse(argc, argv);
  } catch (const CLI::ParseError& e) {
    return app.exit(e) == 0 ? 0 : 2;
  }
  std::string commandLine = "guidegraph";
  for (int i = 1; i < argc; ++i) commandLine += " " + std::string(argv[i]);
  render.commandLine = reference.commandLine = commandLine;
  try {
    if (*renderCmd) return guidegraph::cli::render(common, render);
    if (*referenceCmd) {
      reference.graph = guidegraph::cli::graphsDir() + "/reference.json";
      reference.onlyOutput = guidegraph::cli::kReferenceOutput;
      reference.onlyOutputFile = referenceFile;
      return guidegraph::cli::render(common, reference);
    }
    if (*benchCmd) {
      if (bench.sceneDir.empty())
        bench.sceneDir = guidegraph::cli::graphsDir() + "/../samples/scenes";
      if (!bench.peer.empty() && benchCmd->count("--out") == 0)
        bench.out = "docs/results/performance";
      bench.commandLine = "build/bin/guidegraph";
      for (int i = 1; i < argc; ++i) bench.commandLine += " " + std::string(argv[i]);
      return guidegraph::cli::bench(common, bench);
    }
    if (*exportCmd) return guidegraph::cli::exportScene(exportScene, exportFormat, exportOut);
    if (*compareCmd) {
      return guidegraph::cli::compare(common, compareRef, compareTest, compareMetric, compareMap);
    }
    if (*qualityCmd) return guidegraph::cli::benchQuality(common, qualitySpec, qualityOut);
    if (*ceilingCmd) return guidegraph::cli::benchCeiling(common, ceilingSpec, ceilingOut);
    if (*flickerCmd) return guidegraph::cli::benchFlicker(common, flicker);
    if (*testCmd) return guidegraph::cli::graphTest(common, test);
    if (*graphCmd) return guidegraph::cli::graph(common, graphFile, graphSize, dot, graphScene);
    if (*passesCmd) return guidegraph::cli::passes(common, markdown, jsonSchema);
    if (*viewCmd) {
      auto exe = guidegraph::executableDir() / "guidegraph-view";
      std::vector<std::string> args = viewCmd->remaining();
      std::vector<char*> argvView{const_cast<char*>(exe.c_str())};
      for (std::string& a : args) argvView.push_back(a.data());
      argvView.push_back(nullptr);
      execv(exe.c_str(), argvView.data());
      throw guidegraph::Error("cannot run " + exe.string() +
                              " (it is built when libglfw3-dev and libimgui-dev are installed)");
    }
  } catch (const guidegraph::Error& e) {
    std::fprintf(stderr, "guidegraph: %s\n", e.what());
    return 1;
  } catch (const std::exception& e) {
    std::fprintf(stderr, "guidegraph: unexpected error: %s\n", e.what());
    return 1;
  }
  return 0;
}
