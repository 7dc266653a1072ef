// The G-buffer: the first hit of every pixel with its material, motion vectors against the
// previous frame's camera and linear depth. Rasterized (a graphics pipeline, as the paper
// uses) or ray cast (a compute pass tracing camera rays), with the same outputs. "auto" ray
// casts on CPU devices when the scene has many triangles for the pixels, where it measured
// faster (docs/results/performance.md), and rasterizes on GPUs.
#include <memory>

#include "common/gbuffer_channels.h"
#include "guidegraph/device.h"
#include "guidegraph/error.h"
#include "guidegraph/registry.h"
#include "guidegraph/scene_resources.h"

namespace guidegraph {
namespace {

// Halton radical inverse, for sub-pixel jitter that covers the pixel evenly.
float halton(uint32_t index, uint32_t base) {
  float result = 0.0f, f = 1.0f;
  for (uint32_t i = index; i > 0; i /= base) {
    f /= float(base);
    result += f * float(i % base);
  }
  return result;
}

class GBuffer : public RenderPass {
 public:
  static ParamSchema schema() {
    ParamSchema s;
    s.addBool("jitter", false, "sub-pixel camera jitter (Halton 2,3), for accumulation");
    s.addChoice("method", "auto", {"auto", "raster", "raycast"},
                "raster: a graphics pipeline; raycast: camera rays traced in a compute pass "
                "(the same outputs); auto: raycast on CPU devices where the scene has at least "
                "one triangle per 8 pixels, else raster")
        .recompiles = true;
    return s;
  }

  void reflect(Reflection& r) const override {
    bool raycast = raycasts(r.context());
    for (const GBufferChannel& c : kGBufferChannels) {
      r.addOutput(c.name, c.doc)
          .format(c.format)
          .use(raycast ? TextureUse::Storage : TextureUse::ColorAttachment);
    }
    if (!raycast) {
      r.addInternal("depth", "depth buffer").format(Format::D32F).use(TextureUse::DepthAttachment);
    }
  }

  void compile(CompileContext& ctx) override {
    if (!ctx.scene) throw Error("GBuffer needs a scene (render with --scene)");
    triangles_ = ctx.scene->triangleCount();
    // The same decision reflect() made, from the same graph.
    raycast_ = raycasts({&ctx.device, ctx.scene, ctx.width, ctx.height});
    if (raycast_) {
      raycastProgram_ = std::make_unique<ComputeProgram>(
          ctx.device, ctx.shaders, "GBuffer/GBufferRaycast.comp", ctx.defines);
      return;
    }
    GraphicsProgramDesc desc;
    desc.vertexShader = "GBuffer/GBuffer.vert";
    desc.fragmentShader = "GBuffer/GBuffer.frag";
    desc.defines = ctx.defines;
    for (const GBufferChannel& c : kGBufferChannels) desc.colorFormats.push_back(c.format);
    desc.depthFormat = Format::D32F;
    program_ = std::make_unique<GraphicsProgram>(ctx.device, ctx.shaders, desc);
  }

  void execute(ExecuteContext& ctx) override {
    double jitterX = 0.0, jitterY = 0.0;
    if (params().getBool("jitter")) {
      // Offsets in [-0.5, 0.5) pixels, converted to NDC units.
      uint32_t i = uint32_t(ctx.frame % 64) + 1;
      jitterX = (halton(i, 2) - 0.5) * 2.0 / double(ctx.width);
      jitterY = (halton(i, 3) - 0.5) * 2.0 / double(ctx.height);
    }
    if (raycast_) {
      raycastProgram_->setConstant("jitter", {jitterX, jitterY});
      ctx.bind(*raycastProgram_);
      raycastProgram_->dispatch(ctx.cmd, ctx.width, ctx.height);
      return;
    }
    program_->setConstant("jitter", {jitterX, jitterY});
    ctx.bind(*program_);
    std::vector<Texture*> colors;
    for (const GBufferChannel& c : kGBufferChannels) colors.push_back(&ctx.texture(c.name));
    const float clear[4] = {0.0f, 0.0f, 0.0f, 0.0f};
    program_->draw(ctx.cmd, colors, &ctx.texture("depth"), triangles_ * 3, clear);
  }

 private:
  // `method` resolved for the graph. On lavapipe, rasterizing costs about the triangle count
  // and ray casting about the pixel count: at 320x180 the Cornell box (32 triangles) raster
  // takes 6 ms against 21, the shader ball (64k) 41 against 28, the Sponza (187k) 145 against
  // 109. Without a graph (listing ports), raster.
  bool raycasts(const ReflectContext& graph) const {
    std::string method = params().getString("method");
    if (method != "auto") return method == "raycast";
    if (!graph.device || !graph.device->isSoftware() || !graph.scene) return false;
    return uint64_t(graph.scene->triangleCount()) * 8 >= uint64_t(graph.width) * graph.height;
  }

  std::unique_ptr<GraphicsProgram> program_;
  std::unique_ptr<ComputeProgram> raycastProgram_;
  bool raycast_ = false;
  uint32_t triangles_ = 0;
};

}  // namespace

void registerGBuffer(PassRegistry& registry) {
  registry.add<GBuffer>("GBuffer",
                        "G-buffer, rasterized or ray cast: position, normals, material, "
                        "emission, motion vectors and linear depth of each pixel's first hit.");
}

}  // namespace guidegraph
