// The world-space guide for the bounces after the first (beyond the paper): a fixed-size hashed
// grid of cells, each a Gaussian in its hemisphere's Shirley-Chiu square mixed with the BRDF,
// trained by the stepwise rule from every path vertex's sample. See passes/common/
// world_guide.glsl for the layout and docs/guiding.md for the design.
#include <cmath>
#include <memory>

#include "common/guiding_training.h"
#include "common/world_guide.h"
#include "guidegraph/error.h"
#include "guidegraph/registry.h"
#include "guidegraph/scene_resources.h"

namespace guidegraph {
namespace {

class WorldGuide : public RenderPass {
 public:
  static ParamSchema schema() {
    ParamSchema s;
    s.addInt("capacity", 8192, 64, 1 << 22,
             "cells in the hashed grid (fixed memory: 48 B each, plus 400 B of batch)")
        .recompiles = true;
    s.addFloat("cellSize", 0.04, 1e-5, 1.0,
               "a cell's edge as a fraction of the scene bounding box's diagonal");
    s.addInt("normalBins", 1, 1, 4,
             "normal bins per cube-face side (1: six, one per axis direction)");
    s.addInt("probes", 8, 1, 64, "slots tried per key (linear probing)");
    s.addInt("maxAge", 64, 1, 1 << 20, "frames a cell that no sample reaches is kept");
    s.addInt("sampleInterval", 1, 1, 16,
             "amortised training: the trace's samples are binned in runs of 64, each run in one "
             "frame of this many, staggered (1: every sample every frame)");
    addStepwiseTrainingParams(s, "",
                              {.priorStrength = 0.1,
                               .fitVariance = true,
                               .varianceWeight = true,
                               .outlierClamp = 20.0,
                               .maxWeight = 0.75});
    return s;
  }

  uint64_t cellsBytes() const {
    return kWorldHeaderBytes + kWorldCellBytes * uint64_t(params().getInt("capacity"));
  }

  void reflect(Reflection& r) const override {
    r.addInputBuffer("samples", "the trace's path-vertex samples (GuidedPathTrace.worldSamples)")
        .bytesPerPixel(kWorldSamplesPerPixel * kWorldSampleBytes);
    r.addInputBuffer("prevCells", "last frame's cells (a history edge from this pass's cells)")
        .bytes(cellsBytes());
    r.addOutputBuffer("cells", "the trained cells: header, then a key, age and Γ per cell")
        .bytes(cellsBytes());
    r.addInternalBuffer("batches", "this frame's samples per cell")
        .bytes(kWorldBatchedBytes * kWorldBatch * uint64_t(params().getInt("capacity")));
  }

  void compile(CompileContext& ctx) override {
    if (!ctx.scene) throw Error("WorldGuide needs a scene (render with --scene)");
    Bounds3 bounds = ctx.scene->bounds();
    float diagonal = bounds.empty() ? 1.0f : glm::length(bounds.diagonal());
    cellSize_ = std::max(diagonal, 1e-6f) * params().getFloat("cellSize");
    ShaderDefines defines = ctx.defines;
    defines.insert_or_assign("GUIDING_LOBES", std::string("1"));
    carry_ = std::make_unique<ComputeProgram>(ctx.device, ctx.shaders,
                                              "WorldGuide/WorldGuideCarry.comp", defines);
    bin_ = std::make_unique<ComputeProgram>(ctx.device, ctx.shaders,
                                            "WorldGuide/WorldGuideBin.comp", defines);
    train_ = std::make_unique<ComputeProgram>(ctx.device, ctx.shaders,
                                              "WorldGuide/WorldGuideTrain.comp", defines);
  }

  void execute(ExecuteContext& ctx) override {
    const uint32_t capacity = uint32_t(params().getInt("capacity"));
    const uint32_t samples = uint32_t(kWorldSamplesPerPixel * ctx.width * ctx.height);
    for (ComputeProgram* p : {carry_.get(), bin_.get(), train_.get()}) {
      p->setConstants(params());
      p->setConstant("cellSize", cellSize_);
      p->setConstant("frame", double(ctx.frame + 1));
      p->setConstant("samples", samples);
      ctx.bind(*p);
    }
    carry_->dispatch(ctx.cmd, capacity);
    bin_->dispatch(ctx.cmd, samples);
    train_->dispatch(ctx.cmd, capacity);
  }

 private:
  float cellSize_ = 1.0f;
  std::unique_ptr<ComputeProgram> carry_, bin_, train_;
};

}  // namespace

void registerWorldGuide(PassRegistry& registry) {
  registry.add<WorldGuide>(
      "WorldGuide",
      "World-space guide for bounces after the first: a hashed grid of cells keyed by position "
      "and normal, each a Gaussian + BRDF mixture trained by stepwise EM from path vertices.");
}

}  // namespace guidegraph
