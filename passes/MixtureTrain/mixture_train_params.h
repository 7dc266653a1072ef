// MixtureTrain's parameters and the defines they choose, declared once for the passes that
// train Γ: MixtureTrain (after the trace) and MixtureUpdate (before it, fused with the
// reprojection).
#pragma once

#include <string>

#include "common/guiding_lobes.h"
#include "common/guiding_training.h"
#include "guidegraph/error.h"
#include "guidegraph/params.h"
#include "guidegraph/shader.h"

namespace guidegraph {

inline void addMixtureTrainParams(ParamSchema& s) {
  s.addFloat("kMax", 10.0, 1.0, 1000.0,
             "epochs after which the smoothing factor 0.7^k and the VPL count stop changing");
  s.addInt("fixedSamples", 0, 0, 25,
           "VPLs per pixel and frame (25: the whole 5x5 window); 0: the adaptive N = "
           "(1 - min(k/kMax, 1)) * 15 + 5");
  s.addBool("neighbours", true, "train on the VPLs of the window, not only the pixel's own");
  s.addInt("window", 5, 5, 9,
           "the neighbourhood whose VPLs train a pixel: 5 (5x5, the paper's), 7 or 9; a wider "
           "one batches up to 25 of its VPLs that carry light and counts the dark ones")
      .recompiles = true;
  s.addBool("allSamples", false,
            "train on guided samples too (the paper found this drives pi to 1: an ablation)");
  s.addInt("emIterations", 1, 1, 8,
           "E and M steps per frame on the frame's samples before blending (1: the paper)");
  s.addFloat("glossyRoughness", 0.5, 0.0, 2.0,
             "materials with roughness below this are glossy: pi is capped by glossyMaxWeight");
  s.addFloat("glossyMaxWeight", 0.5, 0.02, 0.95,
             "the largest mixing weight pi on glossy materials (robustness; 0.95: no cap)");
  s.addChoice("rule", "paper", {"paper", "stepwise"},
              "paper: blend each frame's EM estimate by 0.7^k (k <= kMax); stepwise: online EM "
              "on averaged sufficient statistics with step (k+1)^-stepExponent");
  s.addInt("interval", 1, 1, 16,
           "amortised training: each 8x8 tile trains in one frame of this many, the tiles "
           "staggered, and passes its reprojected state on in the others (1: every frame, "
           "the paper)");
  s.addFloat("freshEpochs", 0.0, 0.0, 1000.0,
             "with interval > 1, a pixel whose history has trained fewer than this many "
             "epochs (new, disoccluded or restarted) trains every frame, out of its tile's "
             "turn too (0: only in turn)");
  addStepwiseTrainingParams(s, "stepwise: ", {});
  addGuidingLobesParam(s);
}

// The window and lobe count; `pass` names the pass type in errors.
inline void defineMixtureTraining(const std::string& pass, const Params& params,
                                  ShaderDefines& defines) {
  if (guidingLobes(params) > 1 && params.getString("rule") == "paper")
    throw Error(pass + ": lobes > 1 needs rule \"stepwise\" (the paper's rule has one)");
  int window = params.getInt("window");
  if (window != 5 && window != 7 && window != 9)
    throw Error(pass + ".window: expected 5, 7 or 9, got " + std::to_string(window));
  defines.insert_or_assign("MIXTURE_WINDOW_RADIUS", std::to_string((window - 1) / 2));
  defineGuidingLobes(defines, params);
}

}  // namespace guidegraph
