// HDR to display: exposure, a tone curve, then sRGB encoding into an 8-bit texture.
#include "common/format_defines.h"
#include "guidegraph/compute_pass.h"
#include "guidegraph/registry.h"

namespace guidegraph {
namespace {

class ToneMap : public ComputePass {
 public:
  ToneMap() : ComputePass("ToneMap/ToneMap.comp") {}

  static ParamSchema schema() {
    ParamSchema s;
    s.addFloat("exposure", 0.0, -20.0, 20.0, "exposure compensation in stops (scale 2^exposure)");
    s.addChoice("operator", "aces", {"linear", "reinhard", "aces", "hable"},
                "tone curve: linear clamp, Reinhard x/(1+x), ACES filmic (Narkowicz fit), "
                "Hable (Uncharted 2)");
    s.addFloat("whitePoint", 4.0, 0.01, 1e4, "linear value mapped to white by hable");
    s.addBool("srgb", true, "encode the output with the sRGB transfer function");
    return s;
  }

  void reflect(Reflection& r) const override {
    r.addInput("input", "linear HDR colour (rgba32f, rgba16f or rgba8)");
    r.addOutput("output", "display colour, sRGB encoded").format(Format::RGBA8Unorm);
  }

  void addDefines(const CompileContext& ctx, ShaderDefines& defines) const override {
    defines["INPUT_FORMAT"] = rgbaFloatQualifier(ctx.inputFormat("input"), "input");
  }
};

}  // namespace

void registerToneMap(PassRegistry& registry) {
  registry.add<ToneMap>("ToneMap",
                        "Exposure and tone curve (linear, Reinhard, ACES, Hable), then sRGB "
                        "encoding to an 8-bit display texture.");
}

}  // namespace guidegraph
