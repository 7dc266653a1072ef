// A pass that is one compute shader over the frame, the common case (after kajiya's
// "schema, reflection, dispatch"): the shader's push constants take the parameters of the same
// names, its descriptors bind to the ports of the same names, one thread per pixel. A subclass
// declares schema() and reflect(), names its shader, and overrides the hooks only for what
// parameters and ports do not say.
#pragma once

#include <memory>
#include <string>

#include "guidegraph/pass.h"

namespace guidegraph {

class ComputePass : public RenderPass {
 public:
  void compile(CompileContext& ctx) override;
  void execute(ExecuteContext& ctx) override;

 protected:
  // `shader`: relative to the shader search paths, e.g. "ToneMap/ToneMap.comp".
  explicit ComputePass(std::string shader) : shader_(std::move(shader)) {}

  // Defines beyond the graph's (ctx.defines is already in `defines`); may throw Error.
  virtual void addDefines(const CompileContext&, ShaderDefines&) const {}
  // Sets this frame's constants and bindings that parameters and ports do not name.
  virtual void prepareDispatch(ExecuteContext&, ComputeProgram&) {}

 private:
  std::string shader_;
  std::unique_ptr<ComputeProgram> program_;
};

}  // namespace guidegraph
