#include "guidegraph/compute_pass.h"

namespace guidegraph {

void ComputePass::compile(CompileContext& ctx) {
  ShaderDefines defines = ctx.defines;
  addDefines(ctx, defines);
  program_ = std::make_unique<ComputeProgram>(ctx.device, ctx.shaders, shader_, defines);
}

void ComputePass::execute(ExecuteContext& ctx) {
  program_->setConstants(params());
  ctx.bind(*program_);
  prepareDispatch(ctx, *program_);
  program_->dispatch(ctx.cmd, ctx.width, ctx.height);
}

}  // namespace guidegraph
