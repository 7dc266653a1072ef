// Rasterized G-buffer (a graphics pipeline, as the paper uses): the first hit of every pixel
// with its material, motion vectors against the previous frame's camera and linear depth.
#include <memory>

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

struct Channel {
  const char* name;
  Format format;
  const char* doc;
};

constexpr Channel kChannels[] = {
    {"posW", Format::RGBA32F, "world position; w = 1 where geometry was hit, 0 for background"},
    {"normW", Format::RGBA32F,
     "shading normal (normal-mapped), facing the camera; w: material index + 1"},
    {"faceNormalW", Format::RGBA32F, "geometric normal, facing the camera"},
    {"baseColor", Format::RGBA16F, "glTF base colour (rgb) and metallic (a)"},
    {"specRough", Format::RGBA16F,
     "x: KHR_materials_specular factor, y: perceptual roughness, z: KHR_materials_transmission "
     "factor, w: index of refraction beyond the surface over the camera side's (ior entering a "
     "front face, 1 / ior leaving a back face)"},
    {"emissive", Format::RGBA16F, "radiance emitted towards the camera"},
    {"mvec", Format::RG32F, "motion vector: previous minus current position in UV units"},
    {"linearZ", Format::RG32F, "x: view-space depth, y: its screen-space derivative"},
};

class GBuffer : public RenderPass {
 public:
  static ParamSchema schema() {
    ParamSchema s;
    s.addBool("jitter", false, "sub-pixel camera jitter (Halton 2,3), for accumulation");
    return s;
  }

  void reflect(Reflection& r) const override {
    for (const Channel& c : kChannels)
      r.addOutput(c.name, c.doc).format(c.format).use(TextureUse::ColorAttachment);
    r.addInternal("depth", "depth buffer").format(Format::D32F).use(TextureUse::DepthAttachment);
  }

  void compile(CompileContext& ctx) override {
    if (!ctx.scene) throw Error("GBuffer needs a scene (render with --scene)");
    GraphicsProgramDesc desc;
    desc.vertexShader = "GBuffer/GBuffer.vert";
    desc.fragmentShader = "GBuffer/GBuffer.frag";
    desc.defines = ctx.defines;
    for (const Channel& c : kChannels) desc.colorFormats.push_back(c.format);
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
    for (const Channel& c : kChannels) colors.push_back(&ctx.texture(c.name));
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
