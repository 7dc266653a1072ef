// The SVGF pass. Its per-stage GPU times (pack, reproject, variance, atrous0 .. atrous<N-1>,
// modulate) come with the graph's pass times: Graph::lastTimings(), PassTiming::stages.
#pragma once

namespace guidegraph {

class PassRegistry;

void registerSVGF(PassRegistry& registry);

}  // namespace guidegraph
