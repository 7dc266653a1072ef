// The stepwise training rule's parameters (guiding.glsl's GuidingTraining), declared once for
// the passes that train with it: MixtureTrain per pixel, WorldGuide per cell.
#pragma once

#include <string>

#include "guidegraph/params.h"

namespace guidegraph {

struct StepwiseDefaults {
  double priorStrength = 0.0;
  bool fitVariance = false;
  bool varianceWeight = false;
  double outlierClamp = 0.0;
  double lightingTest = 0.0;
  double maxWeight = 0.95;
  double maxEpochs = 0.0;
};

// `docPrefix` starts each description (e.g. "stepwise: " where the rule is a choice).
inline void addStepwiseTrainingParams(ParamSchema& s, const std::string& docPrefix,
                                      const StepwiseDefaults& d) {
  s.addFloat("stepExponent", 0.7, 0.5, 1.0, docPrefix + "the step size's decay exponent");
  s.addFloat("priorStrength", d.priorStrength, 0.0, 10.0,
             docPrefix + "weight of the MAP prior on the covariance and pi, per batch (0: none)");
  s.addFloat("priorVariance", 0.01, 1e-4, 0.25,
             docPrefix + "the prior lobe's variance per axis in the unit square");
  s.addBool("fitVariance", d.fitVariance,
            docPrefix + "fit the lobe to the estimator's second moment (chi-square EM step)");
  s.addBool("varianceWeight", d.varianceWeight,
            docPrefix + "choose pi by a Newton step on the batch's second moment, not EM");
  s.addFloat("outlierClamp", d.outlierClamp, 0.0, 1e6,
             docPrefix + "cap each training weight at this many mean weights (0: off)");
  s.addFloat("lightingTest", d.lightingTest, 0.0, 4.0,
             docPrefix +
                 "restart the lobes when the batch estimates that sampling them costs more than "
                 "(1 + this) x the variance of sampling the BRDF alone: the light moved (0: off)");
  s.addFloat("maxWeight", d.maxWeight, 0.05, 0.95,
             docPrefix + "the largest total mixing weight pi of the lobes (the BRDF keeps 1 - pi)");
  s.addFloat("maxEpochs", d.maxEpochs, 0.0, 65536.0,
             docPrefix +
                 "k stops counting here, so the step stays at least (maxEpochs + 1)^-"
                 "stepExponent and the fit follows changing light (0: no limit)");
}

}  // namespace guidegraph
