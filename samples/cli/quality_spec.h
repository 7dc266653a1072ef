// bench-quality's spec (samples/bench/*.json): what to render, how long, against what.
#pragma once

#include <cstdint>
#include <filesystem>
#include <map>
#include <optional>
#include <string>
#include <vector>

namespace guidegraph::cli {

struct Config {
  std::string name, graph, output;
  std::vector<std::string> params;
  // The configuration its efficiency is measured against (default: the spec's first), e.g.
  // pt-svgf for a guided graph with SVGF.
  std::string baseline;
};

// A light that moves while the geometry stays: train on `scene`, switch to the sun of `to` (a
// description of the same glTF), and score each frame after the switch against `to`'s reference.
struct LightChange {
  std::string scene, to;
  uint32_t frames = 24;         // scored after the switch
  uint32_t settledFrames = 16;  // of a run trained under `to`'s light: the level to recover to
  uint32_t runs = 1;            // repetitions with other seeds, averaged frame by frame
};

struct Spec {
  std::string name, description;
  std::optional<LightChange> lightChange;
  uint32_t width = 160, height = 90, referenceSpp = 1024, warmup = 2, frames = 16, movingFrames = 8;
  // Frames rendered after the warm-up's reset and before scoring, so temporal state (the
  // guiding mixtures) is trained; the moving camera trains at the path's start pose.
  uint32_t trainFrames = 0;
  float fps = 2.0f;
  std::vector<std::string> referenceParams;  // overrides of graphs/reference.json
  // Per-scene reference sample counts where `referenceSpp` is not enough (small scenes with
  // hard light paths converge slowly but render fast).
  std::map<std::string, uint32_t> referenceSppByScene;
  // Cost at larger sizes: these configurations' per-pass GPU times, each size, same run.
  std::vector<std::string> costSizes, costConfigs;
  uint32_t costFrames = 5;
  // A zoomed inset of the reference and the first two configurations (frame, FLIP map), like
  // the paper's Figure 3: x, y, w, h in pixels of the bench size; empty: none.
  std::vector<uint32_t> crop;
  uint32_t cropScale = 4;
  // Instead of a fixed crop, a window of this size placed per scene where the second
  // configuration's 1-spp frame has the most less error than the first's (display values).
  uint32_t autoCropWidth = 0, autoCropHeight = 0;
  std::vector<std::string> scenes;
  std::vector<Config> configs;
  // Runs of the static camera, each with its own seed; the efficiency figure's interval is
  // taken over them (the first run also gives the tables' images and medians).
  uint32_t seeds = 1;
};

// Reads and checks a spec; errors name the file and the field.
Spec loadSpec(const std::filesystem::path& file);

// The configuration named `name` (nullptr: none).
const Config* findConfig(const Spec& spec, const std::string& name);

}  // namespace guidegraph::cli
