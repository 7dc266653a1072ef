// Shows what the guide learned (docs/viewer.md): per-pixel views of Γ and the VPLs as graph
// outputs, and one pixel's lobes, BRDF and window VPLs in a small buffer the viewer's
// inspector draws (guide_probe.h).
#include <memory>

#include "GuideDebug/guide_probe.h"
#include "common/gbuffer_channels.h"
#include "common/guiding_lobes.h"
#include "guidegraph/registry.h"

namespace guidegraph {
namespace {

class GuideDebug : public RenderPass {
 public:
  static ParamSchema schema() {
    ParamSchema s;
    s.addInt("probeX", -1, -1, 1 << 15, "the inspected pixel's column (-1: none)");
    s.addInt("probeY", -1, -1, 1 << 15, "the inspected pixel's row (-1: none)");
    s.addFloat("kMax", 10.0, 1.0, 1e6, "epochs shown as the top of the `epochs` ramp");
    addGuidingLobesParam(s);
    return s;
  }

  void reflect(Reflection& r) const override {
    addGBufferInputs(r, {"posW", "normW", "baseColor", "specRough"});
    guidingPort(r.addInput("moments", "Γ's moments (MixtureTrain.mixtureMoments)"), params());
    guidingPort(r.addInput("state", "Γ's E[XY], pi, k (MixtureTrain.mixtureState)"), params());
    r.addInputBuffer("vpl", "the VPL buffer Π (GuidedPathTrace.vpl)").bytesPerPixel(48);
    r.addOutput("weight", "pi (sum over lobes), dark blue 0 to yellow 1; grey: untrained (k < 1)")
        .format(Format::RGBA8Unorm);
    r.addOutput("epochs", "k, the epochs trained, 0 to kMax").format(Format::RGBA8Unorm);
    r.addOutput("meanDirection", "the heaviest lobe's mean as a world direction, 0.5 + 0.5 d")
        .format(Format::RGBA8Unorm);
    r.addOutput("spread",
                "the heaviest lobe's wider standard deviation in the square, 0.01 "
                "(blue) to 0.5 (yellow), log scale")
        .format(Format::RGBA8Unorm);
    r.addOutput("vplRadiance", "Li of each pixel's VPL (0 where none)").format(Format::RGBA32F);
    r.addOutputBuffer("probe", "the inspected pixel's guide (passes/GuideDebug/guide_probe.h)")
        .bytes(GuideProbe::kBytes);
  }

  void compile(CompileContext& ctx) override {
    ShaderDefines defines = ctx.defines;
    defineGuidingLobes(defines, params());
    views_ = std::make_unique<ComputeProgram>(ctx.device, ctx.shaders, "GuideDebug/GuideDebug.comp",
                                              defines);
    probe_ = std::make_unique<ComputeProgram>(ctx.device, ctx.shaders, "GuideDebug/GuideProbe.comp",
                                              defines);
  }

  void execute(ExecuteContext& ctx) override {
    for (ComputeProgram* p : {views_.get(), probe_.get()}) {
      p->setConstants(params());
      ctx.bind(*p);
    }
    views_->dispatch(ctx.cmd, ctx.width, ctx.height);
    probe_->dispatch(ctx.cmd, GuideProbe::kGrid, GuideProbe::kGrid);
  }

 private:
  std::unique_ptr<ComputeProgram> views_, probe_;
};

}  // namespace

void registerGuideDebug(PassRegistry& registry) {
  registry.add<GuideDebug>(
      "GuideDebug",
      "What the guide learned: pi, epochs, the lobe's mean direction and spread and the VPL "
      "radiance per pixel, and one pixel's lobes, BRDF and window VPLs for the viewer's "
      "inspector.");
}

}  // namespace guidegraph
