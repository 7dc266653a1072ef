// Reproject and MixtureTrain fused into one pass before the trace (MixtureUpdate.comp): Γ read
// and written once per frame, trained on last frame's VPLs.
#include "MixtureTrain/mixture_train_params.h"
#include "Reproject/reproject_params.h"
#include "common/gbuffer_channels.h"
#include "common/guiding_lobes.h"
#include "guidegraph/compute_pass.h"
#include "guidegraph/registry.h"

namespace guidegraph {
namespace {

class MixtureUpdate : public ComputePass {
 public:
  MixtureUpdate() : ComputePass("MixtureUpdate/MixtureUpdate.comp") {}

  static ParamSchema schema() {
    ParamSchema s;
    addReprojectParams(s, /*glossyRoughness=*/false);
    addMixtureTrainParams(s);  // its glossyRoughness also marks view-dependent history
    return s;
  }

  void reflect(Reflection& r) const override {
    addGBufferInputs(r, {"mvec", "posW", "normW", "baseColor", "specRough"});
    r.addInput("prevPosW", "last frame's posW (history edge)").format(Format::RGBA32F);
    r.addInput("prevNormW", "last frame's normW (history edge)").format(Format::RGBA32F);
    guidingPort(r.addInput("prevMoments", "last frame's moments, this pass's own (history edge)"),
                params());
    guidingPort(r.addInput("prevState", "last frame's E[XY], pi, k, w (history edge)"), params());
    r.addInputBuffer("prevVpl", "last frame's VPL buffer, the trace's (history edge)");
    guidingPort(
        r.addOutput("mixtureMoments",
                    "trained E[X], E[Y], E[X^2], E[Y^2], in this frame's hemisphere frames"),
        params());
    guidingPort(r.addOutput("mixtureState", "trained E[XY], pi, k, mean weight"), params());
  }

  void addDefines(const CompileContext&, ShaderDefines& defines) const override {
    defineMixtureTraining("MixtureUpdate", params(), defines);
  }

  void prepareDispatch(ExecuteContext& ctx, ComputeProgram& program) override {
    bool valid = ctx.historyValid("prevMoments") && ctx.historyValid("prevPosW") &&
                 ctx.historyValid("prevVpl");
    program.setConstant("historyValid", valid ? 1 : 0);
  }
};

}  // namespace

void registerMixtureUpdate(PassRegistry& registry) {
  registry.add<MixtureUpdate>(
      "MixtureUpdate",
      "Reproject and MixtureTrain in one pass before the trace: Γ carried from last frame's "
      "pixels, then trained by online EM on last frame's VPLs of its window (in its tile's "
      "turn, or while young), read and written once per frame.");
}

}  // namespace guidegraph
