// Progressive mean over frames. Single-precision running sums lose the last frames' detail
// after a few thousand frames, so the sum is kept either Kahan-compensated in float or in
// double precision; both stay exact to float rounding over 64k frames.
#include <memory>

#include "common/format_defines.h"
#include "guidegraph/device.h"
#include "guidegraph/registry.h"

namespace guidegraph {
namespace {

class Accumulate : public RenderPass {
 public:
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

  void compile(CompileContext& ctx) override {
    std::string precision = params().getString("precision");
    if (precision == "double" && !ctx.device.supportsFloat64()) {
      throw Error("precision \"double\" needs shaderFloat64, which " + ctx.device.name() +
                  " lacks; use \"compensated\"");
    }
    ShaderDefines defines = ctx.defines;
    defines["INPUT_FORMAT"] = rgbaFloatQualifier(ctx.inputFormat("input"), "input");
    defines["PRECISION"] = precision == "compensated" ? "0" : precision == "double" ? "1" : "2";
    program_ = std::make_unique<ComputeProgram>(ctx.device, ctx.shaders,
                                                "Accumulate/Accumulate.comp", defines);
    count_ = 0;
  }

  void reset() override { count_ = 0; }

  void execute(ExecuteContext& ctx) override {
    if (ctx.resetRequested()) count_ = 0;
    uint32_t maxFrames = uint32_t(params().getInt("maxFrames"));
    bool enabled = params().getBool("enabled");
    // Past maxFrames the sum is left alone and the mean stays put.
    bool add = !enabled || maxFrames == 0 || count_ < maxFrames;
    if (add) ++count_;
    program_->setConstants(params());  // enabled
    program_->setConstant("count", count_);
    program_->setConstant("add", add ? 1 : 0);
    program_->setConstant("width", ctx.width);
    ctx.bind(*program_);
    program_->dispatch(ctx.cmd, ctx.width, ctx.height);
    if (!enabled) count_ = 0;
  }

 private:
  std::unique_ptr<ComputeProgram> program_;
  uint32_t count_ = 0;
};

}  // namespace

void registerAccumulate(PassRegistry& registry) {
  registry.add<Accumulate>("Accumulate",
                           "Progressive mean over frames (compensated, double or single "
                           "precision), reset when the graph resets.");
}

}  // namespace guidegraph
