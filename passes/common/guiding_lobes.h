// The number of Gaussian lobes per pixel, one parameter shared by the three guiding passes
// (Reproject, GuidedPathTrace, MixtureTrain): it sizes Γ's array layers, so a graph whose
// passes disagree fails to compile with a layer mismatch on the edge between them.
#pragma once

#include <string>

#include "guidegraph/params.h"
#include "guidegraph/pass.h"
#include "guidegraph/shader.h"

namespace guidegraph {

inline void addGuidingLobesParam(ParamSchema& s) {
  s.addInt("lobes", 1, 1, 4,
           "Gaussian lobes per pixel (1: the paper; more need MixtureTrain's stepwise rule); "
           "Γ gets one array layer per lobe")
      .recompiles = true;
}

inline uint32_t guidingLobes(const Params& p) {
  return uint32_t(p.getInt("lobes"));
}

// A port of Γ (moments, or E[XY], pi, k, mean weight): rgba32f, one array layer per lobe.
inline PortBuilder guidingPort(PortBuilder port, const Params& p) {
  return port.format(Format::RGBA32F).layers(guidingLobes(p));
}

inline void defineGuidingLobes(ShaderDefines& defines, const Params& p) {
  defines.insert_or_assign("GUIDING_LOBES", std::to_string(guidingLobes(p)));
}

}  // namespace guidegraph
