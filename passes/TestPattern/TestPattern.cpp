// A procedural image source for graphs and tests that need input without a scene: a smooth
// gradient, optionally with per-pixel uniform noise whose expected value is the gradient.
#include "guidegraph/compute_pass.h"
#include "guidegraph/registry.h"

namespace guidegraph {
namespace {

class TestPattern : public ComputePass {
 public:
  TestPattern() : ComputePass("TestPattern/TestPattern.comp") {}

  static ParamSchema schema() {
    ParamSchema s;
    s.addChoice("pattern", "gradient", {"gradient", "noise", "checker"},
                "gradient: smooth ramp; noise: ramp plus zero-mean uniform noise per frame; "
                "checker: 8-pixel checkerboard");
    s.addFloat("amplitude", 0.5, 0.0, 1e6, "noise amplitude (noise is in [-amplitude, amplitude])");
    s.addFloat("intensity", 1.0, 0.0, 1e6, "scale of the whole pattern (HDR values are fine)");
    return s;
  }

  void reflect(Reflection& r) const override {
    r.addOutput("color", "the pattern, linear RGB").format(Format::RGBA32F);
  }

  void prepareDispatch(ExecuteContext& ctx, ComputeProgram& program) override {
    program.setConstant("frame", double(ctx.frame));
    program.setConstant("seed", double(ctx.seed));
  }
};

}  // namespace

void registerTestPattern(PassRegistry& registry) {
  registry.add<TestPattern>("TestPattern",
                            "Procedural test image (gradient, noise or checker) for graphs and "
                            "tests that need an input without a scene.");
}

}  // namespace guidegraph
