// The guiding training pass: one online-EM step per pixel over VPLs of its window (5x5, the
// paper's, or wider), see MixtureTrain.comp and docs/guiding.md.
#include <string>

#include "MixtureTrain/mixture_train_params.h"
#include "common/gbuffer_channels.h"
#include "guidegraph/compute_pass.h"
#include "guidegraph/device.h"
#include "guidegraph/error.h"
#include "guidegraph/registry.h"

namespace guidegraph {
namespace {

class MixtureTrain : public ComputePass {
 public:
  MixtureTrain() : ComputePass("MixtureTrain/MixtureTrain.comp") {}

  static ParamSchema schema() {
    ParamSchema s;
    addMixtureTrainParams(s);
    s.addChoice("preload", "auto", {"auto", "shared", "direct"},
                "shared: the workgroup preloads its tile's window into shared memory (the "
                "paper's); direct: each pixel reads the VPL buffer itself (the same result); "
                "auto: direct on CPU devices, where it measured 10-20% faster, else shared")
        .recompiles = true;
    return s;
  }

  void reflect(Reflection& r) const override {
    addGBufferInputs(r, {"posW", "normW", "baseColor", "specRough"});
    guidingPort(r.addInput("moments", "this frame's reprojected moments (from Reproject)"),
                params());
    guidingPort(r.addInput("state", "this frame's reprojected E[XY], pi, k, w (from Reproject)"),
                params());
    r.addInputBuffer("vpl", "the trace's VPL buffer");
    guidingPort(r.addOutput("mixtureMoments", "trained E[X], E[Y], E[X^2], E[Y^2]"), params());
    guidingPort(r.addOutput("mixtureState", "trained E[XY], pi, k, mean weight"), params());
  }

  void addDefines(const CompileContext& context, ShaderDefines& defines) const override {
    defineMixtureTraining("MixtureTrain", params(), defines);
    std::string preload = params().getString("preload");
    if (preload == "shared" || (preload == "auto" && !context.device.isSoftware()))
      defines.insert_or_assign("MIXTURE_PRELOAD", "1");
  }
};

}  // namespace

void registerMixtureTrain(PassRegistry& registry) {
  registry.add<MixtureTrain>(
      "MixtureTrain",
      "Online EM of the per-pixel guiding mixture (one Gaussian in the Shirley-Chiu square plus "
      "the BRDF) from the VPLs of a 5x5 window preloaded into shared memory.");
}

}  // namespace guidegraph
