// `guidegraph bench-flicker`: temporal stability and accuracy of denoised graphs on a static
// camera. Per frame: the mean absolute difference from the previous frame (tone-mapped and
// linear), relMSE and FLIP against a cached converged reference, for the graph's denoised
// output and its unfiltered 1-spp input; plus the SVGF pass's cost per stage.
#pragma once

#include <cstdint>
#include <string>

#include "commands.h"

namespace guidegraph::cli {

struct FlickerOptions {
  std::string graphs = "pt_svgf,pg_svgf";  // names in graphs/ (or paths to .json files)
  std::string scenes = "cornell-box";      // names in samples/scenes
  std::string size = "160x90";
  uint32_t frames = 64;
  uint32_t referenceSpp = 1024;
  std::string out = "docs/results/svgf";
  std::string referenceDir;  // empty: ReferenceCache::defaultFolder()
  bool plot = true;          // run scripts/plot_flicker.py when the Python environment exists
};

int benchFlicker(const CommonOptions& common, const FlickerOptions& options);

}  // namespace guidegraph::cli
