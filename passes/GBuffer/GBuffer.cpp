// Rasterized G-buffer (a graphics pipeline, as the paper uses): the first hit of every pixel
// with its material, motion vectors against the previous frame's camera and linear depth.
#include <memory>

#include "common/gbuffer_channels.h"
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
    return s;
  }

  void reflect(Reflection& r) const override {
    for (const GBufferChannel& c : kGBufferChannels)
      r.addOutput(c.name, c.doc).format(c.format).use(TextureUse::ColorAttachment);
    r.addInternal("depth", "depth buffer").format(Format::D32F).use(TextureUse::DepthAttachment);
  }

  void compile(CompileContext& ctx) override {
    if (!ctx.scene) throw Error("GBuffer needs a scene (render with --scene)");
    GraphicsProgramDesc desc;
    desc.vertexShader = "GBuffer/GBuffer.vert";
    desc.fragmentShader = "GBuffer/GBuffer.frag";
    desc.defines = ctx.defines;
    for (const GBufferChannel& c : kGBufferChannels) desc.colorFormats.push_back(c.format);
    desc.depthFormat = Format::D32F;
    program_ = std::make_unique<GraphicsProgram>(ctx.device, ctx.shaders, desc);
    triangles_ = ctx.scene->triangleCount();
  }

  void execute(ExecuteContext& ctx) override {
    double jitterX = 0.0, jitterY = 0.0;
    if (params().getBool("jitter")) {
      // Offsets in [-0.5, 0.5) pixels, converted to NDC units.
      uint32_t i = uint32_t(ctx.frame % 64) + 1;
      jitterX = (halton(i, 2) - 0.5) * 2.0 / double(ctx.width);
      jitterY = (halton(i, 3) - 0.5) * 2.0 / double(ctx.height);
    }
    program_->setConstant("jitter", {jitterX, jitterY});
    ctx.bind(*program_);
    std::vector<Texture*> colors;
    for (const GBufferChannel& c : kGBufferChannels) colors.push_back(&ctx.texture(c.name));
    const float clear[4] = {0.0f, 0.0f, 0.0f, 0.0f};
    program_->draw(ctx.cmd, colors, &ctx.texture("depth"), triangles_ * 3, clear);
  }

 private:
  std::unique_ptr<GraphicsProgram> program_;
  uint32_t triangles_ = 0;
};

}  // namespace

void registerGBuffer(PassRegistry& registry) {
  registry.add<GBuffer>("GBuffer",
                        "Rasterized G-buffer: position, normals, material, emission, motion "
                        "vectors and linear depth of each pixel's first hit.");
}

}  // namespace guidegraph
