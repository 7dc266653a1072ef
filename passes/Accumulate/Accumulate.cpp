// Progressive mean over frames. Single-precision running sums lose the last frames' detail
// after a few thousand frames, so the sum is kept either Kahan-compensated in float or in
// double precision; both stay exact to float rounding over 64k frames.
#include "common/format_defines.h"
#include "guidegraph/compute_pass.h"
#include "guidegraph/device.h"
#include "guidegraph/registry.h"

namespace guidegraph {
namespace {

class Accumulate : public ComputePass {
 public:
  Accumulate() : ComputePass("Accumulate/Accumulate.comp") {}

  static ParamSchema schema() {
    ParamSchema s;
    s.addChoice("precision", "compensated", {"compensated", "double", "single"},
                "running sum: Kahan-compensated float, double (needs shaderFloat64) or plain "
                "float")
        .recompiles = true;
    s.addInt("maxFrames", 0, 0, 1 << 30, "stop accumulating after this many frames (0: never)");
    s.addBool("enabled", true, "when false, the output is this frame's input");
    return s;
  }

  void reflect(Reflection& r) const override {
    r.addInput("input", "this frame's colour (rgba32f, rgba16f or rgba8)");
    r.addOutput("output", "mean of all frames since the last reset").format(Format::RGBA32F);
    if (params().getString("precision") == "double") {
      r.addInternalBuffer("sum", "per-pixel dvec4 running sum").bytesPerPixel(32).persistent();
    } else {
      r.addInternal("sum", "running sum").format(Format::RGBA32F).persistent();
      r.addInternal("compensation", "Kahan compensation term").format(Format::RGBA32F).persistent();
    }
  }

  void addDefines(const CompileContext& ctx, ShaderDefines& defines) const override {
    if (params().getString("precision") == "double" && !ctx.device.supportsFloat64()) {
      throw Error("precision \"double\" needs shaderFloat64, which " + ctx.device.name() +
                  " lacks; use \"compensated\"");
    }
    defines["INPUT_FORMAT"] = rgbaFloatQualifier(ctx.inputFormat("input"), "input");
    defines["PRECISION"] = std::to_string(params().getChoiceIndex("precision"));
  }

  void compile(CompileContext& ctx) override {
    ComputePass::compile(ctx);
    count_ = 0;
  }

  void reset() override { count_ = 0; }

  void prepareDispatch(ExecuteContext& ctx, ComputeProgram& program) override {
    if (ctx.resetRequested()) count_ = 0;
    uint32_t maxFrames = uint32_t(params().getInt("maxFrames"));
    bool enabled = params().getBool("enabled");
    // Past maxFrames the sum is left alone and the mean stays put; disabled, the output is
    // the input and the next enabled frame starts over.
    bool add = !enabled || maxFrames == 0 || count_ < maxFrames;
    if (add) ++count_;
    program.setConstant("count", count_);
    program.setConstant("add", add ? 1 : 0);
    program.setConstant("width", ctx.width);
    if (!enabled) count_ = 0;
  }

 private:
  uint32_t count_ = 0;
};

}  // namespace

void registerAccumulate(PassRegistry& registry) {
  registry.add<Accumulate>("Accumulate",
                           "Progressive mean over frames (compensated, double or single "
                           "precision), reset when the graph resets.");
}

}  // namespace guidegraph
