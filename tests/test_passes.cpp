#include "test_passes.h"

#include <memory>
#include <string>

namespace guidegraph::test {
namespace {

struct Value {
  float value;
};

class Const : public RenderPass {
 public:
  static ParamSchema schema() {
    ParamSchema s;
    s.addFloat("value", 1.0, -1e30, 1e30, "value written to every channel");
    s.addBool("half", false, "write a half-size output");
    return s;
  }
  void reflect(Reflection& r) const override {
    r.addOutput("out", "constant")
        .format(Format::RGBA32F)
        .scale(params().getBool("half") ? 0.5f : 1.0f);
  }
  void compile(CompileContext& ctx) override {
    program_ = std::make_unique<ComputeProgram>(ctx.device, ctx.shaders, "testpasses/Const.comp");
  }
  void execute(ExecuteContext& ctx) override {
    program_->setConstants(Value{params().getFloat("value")});
    Texture& out = ctx.texture("out");
    program_->set("outputImage", out);
    program_->dispatch(ctx.cmd, out.width, out.height);
  }
  std::unique_ptr<ComputeProgram> program_;
};

class Add : public RenderPass {
 public:
  static ParamSchema schema() { return {}; }
  void reflect(Reflection& r) const override {
    r.addInput("a", "first").format(Format::RGBA32F);
    r.addInput("b", "second").format(Format::RGBA32F).optional();
    r.addOutput("out", "a + b").format(Format::RGBA32F);
  }
  void compile(CompileContext& ctx) override {
    program_ = std::make_unique<ComputeProgram>(ctx.device, ctx.shaders, "testpasses/Add.comp");
  }
  void execute(ExecuteContext& ctx) override {
    program_->set("a", ctx.texture("a"));
    // Unconnected b: add a to itself scaled by zero, i.e. read a twice.
    program_->set("b", ctx.has("b") ? ctx.texture("b") : ctx.texture("a"));
    program_->setConstants(Value{ctx.has("b") ? 1.0f : 0.0f});
    program_->set("outputImage", ctx.texture("out"));
    program_->dispatch(ctx.cmd, ctx.width, ctx.height);
  }
  std::unique_ptr<ComputeProgram> program_;
};

class Counter : public RenderPass {
 public:
  static ParamSchema schema() { return {}; }
  void reflect(Reflection& r) const override {
    r.addInput("previous", "last frame's count").format(Format::RGBA32F);
    r.addOutput("count", "previous + 1, or 1 when history is invalid").format(Format::RGBA32F);
  }
  void compile(CompileContext& ctx) override {
    program_ =
        std::make_unique<ComputeProgram>(ctx.device, ctx.shaders, "testpasses/Increment.comp");
  }
  void execute(ExecuteContext& ctx) override {
    historyWasValid.push_back(ctx.historyValid("previous"));
    program_->setConstants(Value{ctx.historyValid("previous") ? 1.0f : 0.0f});
    program_->set("previous", ctx.texture("previous"));
    program_->set("outputImage", ctx.texture("count"));
    program_->dispatch(ctx.cmd, ctx.width, ctx.height);
  }
  std::vector<bool> historyWasValid;
  std::unique_ptr<ComputeProgram> program_;
};

class Sink : public RenderPass {
 public:
  static ParamSchema schema() { return {}; }
  void reflect(Reflection& r) const override {
    r.addInput("in", "needs rgba16f").format(Format::RGBA16F);
    r.addOutput("out", "unused").format(Format::RGBA16F);
  }
  void execute(ExecuteContext&) override {}
};

class BufferSource : public RenderPass {
 public:
  static ParamSchema schema() { return {}; }
  void reflect(Reflection& r) const override {
    r.addOutputBuffer("data", "16 bytes per pixel").bytesPerPixel(16);
  }
  void execute(ExecuteContext&) override {}
};

// A buffer history: each word is last frame's plus one.
class BufferCounter : public RenderPass {
 public:
  static constexpr uint32_t kWords = 100;
  static ParamSchema schema() { return {}; }
  void reflect(Reflection& r) const override {
    r.addInputBuffer("previous", "last frame's counts").bytes(kWords * 4);
    r.addOutputBuffer("count", "previous + 1 per word").bytes(kWords * 4);
  }
  void compile(CompileContext& ctx) override {
    program_ = std::make_unique<ComputeProgram>(ctx.device, ctx.shaders,
                                                "testpasses/IncrementBuffer.comp");
  }
  void execute(ExecuteContext& ctx) override {
    program_->setConstants(kWords);
    program_->set("previous", ctx.buffer("previous"));
    program_->set("count", ctx.buffer("count"));
    program_->dispatch(ctx.cmd, kWords);
  }
  std::unique_ptr<ComputeProgram> program_;
};

// Writes a constant `stages` times, marking a stage ("s0", "s1", ...) after each write.
class Staged : public RenderPass {
 public:
  static ParamSchema schema() {
    ParamSchema s;
    s.addInt("stages", 2, 0, 200, "stage marks per frame");
    return s;
  }
  void reflect(Reflection& r) const override {
    r.addOutput("out", "constant").format(Format::RGBA32F);
  }
  void compile(CompileContext& ctx) override {
    program_ = std::make_unique<ComputeProgram>(ctx.device, ctx.shaders, "testpasses/Const.comp");
  }
  void execute(ExecuteContext& ctx) override {
    program_->setConstants(Value{1.0f});
    program_->set("outputImage", ctx.texture("out"));
    for (int i = 0; i < params().getInt("stages"); ++i) {
      program_->dispatch(ctx.cmd, ctx.width, ctx.height);
      ctx.markStage(("s" + std::to_string(i)).c_str());
    }
  }
  std::unique_ptr<ComputeProgram> program_;
};

}  // namespace

void registerTestPasses(PassRegistry& registry) {
  registry.add<Staged>("Staged", "test: marks stages");
  registry.add<Const>("Const", "test: constant image");
  registry.add<Add>("Add", "test: a + b");
  registry.add<Counter>("Counter", "test: history counter");
  registry.add<Sink>("Sink", "test: needs rgba16f input");
  registry.add<BufferSource>("BufferSource", "test: a buffer output");
  registry.add<BufferCounter>("BufferCounter", "test: history counter in a buffer");
}

}  // namespace guidegraph::test
