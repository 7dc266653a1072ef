// Reprojects the guiding state Γ (two rgba32f textures) into the current frame; see
// Reproject.comp and docs/guiding.md.
#include "Reproject/reproject_params.h"
#include "common/gbuffer_channels.h"
#include "common/guiding_lobes.h"
#include "guidegraph/compute_pass.h"
#include "guidegraph/registry.h"

namespace guidegraph {
namespace {

class Reproject : public ComputePass {
 public:
  Reproject() : ComputePass("Reproject/Reproject.comp") {}

  static ParamSchema schema() {
    ParamSchema s;
    addReprojectParams(s);
    addGuidingLobesParam(s);
    return s;
  }

  void reflect(Reflection& r) const override {
    addGBufferInputs(r, {"mvec", "posW", "normW", "specRough"});
    r.addInput("prevPosW", "last frame's posW (history edge)").format(Format::RGBA32F);
    r.addInput("prevNormW", "last frame's normW (history edge)").format(Format::RGBA32F);
    guidingPort(r.addInput("prevMoments", "last frame's trained moments (history edge)"), params());
    guidingPort(r.addInput("prevState", "last frame's trained E[XY], pi, k, w (history edge)"),
                params());
    guidingPort(r.addOutput("moments", "E[X], E[Y], E[X^2], E[Y^2] in this frame's frames"),
                params());
    guidingPort(r.addOutput("state", "E[XY], pi, k, mean weight"), params());
  }

  void addDefines(const CompileContext&, ShaderDefines& defines) const override {
    defineGuidingLobes(defines, params());
  }

  void prepareDispatch(ExecuteContext& ctx, ComputeProgram& program) override {
    bool valid = ctx.historyValid("prevMoments") && ctx.historyValid("prevPosW");
    program.setConstant("historyValid", valid ? 1 : 0);
  }
};

}  // namespace

void registerReproject(PassRegistry& registry) {
  registry.add<Reproject>(
      "Reproject",
      "Moves the guiding state from the previous frame's pixels to this frame's: motion "
      "vectors, depth and normal rejection, whole-texel fetches, statistics moved between "
      "hemisphere frames.");
}

}  // namespace guidegraph
