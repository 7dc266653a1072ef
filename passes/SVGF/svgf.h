// The SVGF pass's host API: per-stage GPU times of the last executed frame, read from the
// pass's own timestamp queries (the graph times whole passes only).
#pragma once

#include <string>
#include <vector>

namespace guidegraph {

class PassRegistry;
class RenderPass;

void registerSVGF(PassRegistry& registry);

struct SvgfStageTiming {
  std::string stage;  // pack, reproject, variance, atrous0 .. atrous<N-1>, modulate
  double ms = 0.0;
};

// The stages of the last frame `pass` executed, in order; empty if the device has no
// timestamps or the pass has not run since it was compiled. Call after Graph::execute().
// Throws guidegraph::Error if `pass` is not an SVGF pass.
std::vector<SvgfStageTiming> svgfStageTimings(RenderPass& pass);

}  // namespace guidegraph
