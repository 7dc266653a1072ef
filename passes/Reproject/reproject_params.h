// Reproject's parameters, declared once for the passes that reproject Γ: Reproject, and
// MixtureUpdate, which trains in the same dispatch.
#pragma once

#include "guidegraph/params.h"

namespace guidegraph {

// `glossyRoughness`: false where the pass declares its own (MixtureUpdate: one definition of
// glossy for its reprojection and its training).
inline void addReprojectParams(ParamSchema& s, bool glossyRoughness = true) {
  s.addFloat("depthThreshold", 0.02, 0.0, 1e9,
             "reject history whose surface lies off this one's tangent plane by more than "
             "this fraction of the view distance");
  s.addFloat("normalThreshold", 0.9, -1.0, 1.0,
             "reject history whose normal's cosine to this one is below this");
  s.addBool("transformStatistics", true,
            "move the moments from the old normal's hemisphere frame to the new one "
            "(off: an ablation that reuses the old square coordinates)");
  s.addFloat("viewThreshold", 0.999, -1.0, 1.0,
             "on glossy surfaces, reject history when the view direction's cosine to last "
             "frame's is below this (the learned lobe follows the view there)");
  if (glossyRoughness) {
    s.addFloat(
        "glossyRoughness", 0.5, 0.0, 2.0,
        "surfaces with roughness below this count as view-dependent (0: none; above 1: all)");
  }
  s.addBool("materialCut", true,
            "reject history whose material differs (normW.w: material index + 1; 0, as from "
            "a host's G-buffer without it, never cuts)");
}

}  // namespace guidegraph
