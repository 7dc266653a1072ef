// An image file as a graph source: the host names the file with setImageLoaderFile(); the
// pass keeps the decoded pixels in a host-visible buffer and copies them into its output
// each frame (the output may be a transient, aliased texture).
#include <algorithm>
#include <cctype>
#include <cmath>
#include <memory>
#include <span>

#include "ImageLoader/image_loader.h"
#include "guidegraph/device.h"
#include "guidegraph/image_io.h"
#include "guidegraph/registry.h"
#include "guidegraph/resource.h"

namespace guidegraph {

namespace {

float srgbToLinear(float c) {
  return c <= 0.04045f ? c / 12.92f : std::pow((c + 0.055f) / 1.055f, 2.4f);
}

// Formats whose values are linear light; everything else is display-encoded sRGB.
bool storesLinear(const std::filesystem::path& file) {
  std::string ext = file.extension().string();
  std::transform(ext.begin(), ext.end(), ext.begin(),
                 [](unsigned char c) { return std::tolower(c); });
  return ext == ".exr" || ext == ".hdr" || ext == ".pfm";
}

// Interleaved RGBA, linear: grey for one channel, zero blue for two, alpha 1 when absent.
std::vector<float> toLinearRgba(const Image& image, bool linear) {
  size_t count = size_t(image.width) * image.height;
  std::vector<float> rgba(4 * count);
  for (size_t i = 0; i < count; ++i) {
    const float* src = &image.pixels[i * image.channels];
    float c[4] = {0.0f, 0.0f, 0.0f, 1.0f};
    if (image.channels == 1) {
      c[0] = c[1] = c[2] = src[0];
    } else {
      for (uint32_t k = 0; k < std::min(image.channels, 4u); ++k) c[k] = src[k];
    }
    for (int k = 0; k < 3; ++k) rgba[4 * i + k] = linear ? c[k] : srgbToLinear(c[k]);
    rgba[4 * i + 3] = c[3];
  }
  return rgba;
}

}  // namespace

// Not in the anonymous namespace: setImageLoaderFile finds it with dynamic_cast.
class ImageLoader : public RenderPass {
 public:
  static ParamSchema schema() { return {}; }

  void reflect(Reflection& r) const override {
    r.addOutput("color", "the image, linear RGB (alpha as stored, else 1)").format(Format::RGBA32F);
  }

  void compile(CompileContext& ctx) override {
    device_ = &ctx.device;
    width_ = ctx.width;
    height_ = ctx.height;
    program_ = std::make_unique<ComputeProgram>(ctx.device, ctx.shaders,
                                                "ImageLoader/ImageLoader.comp", ctx.defines);
    pixels_.reset();
    if (!file_.empty()) load();
  }

  void execute(ExecuteContext& ctx) override {
    if (!pixels_) {
      throw Error(name() + ": no image file set (the host calls setImageLoaderFile)");
    }
    program_->setConstant("width", ctx.width);
    program_->setConstant("height", ctx.height);
    program_->set("pixels", pixels_->buffer());
    ctx.bind(*program_);
    program_->dispatch(ctx.cmd, ctx.width, ctx.height);
  }

  void setFile(std::filesystem::path file) {
    file_ = std::move(file);
    if (device_) load();  // compiled already: load now so errors surface at the call
  }

 private:
  void load() {
    Image image = loadImage(file_);  // throws naming the file when missing or unreadable
    if (image.width != width_ || image.height != height_) {
      throw Error(file_.string() + ": image is " + std::to_string(image.width) + "x" +
                  std::to_string(image.height) + " but graph pass '" + name() + "' runs at " +
                  std::to_string(width_) + "x" + std::to_string(height_));
    }
    std::vector<float> rgba = toLinearRgba(image, storesLinear(file_));
    pixels_ =
        std::make_unique<HostBuffer>(*device_, rgba.size() * sizeof(float), name() + ".pixels");
    pixels_->write(std::span<const float>(rgba));
  }

  std::filesystem::path file_;
  Device* device_ = nullptr;
  uint32_t width_ = 0, height_ = 0;
  std::unique_ptr<HostBuffer> pixels_;
  std::unique_ptr<ComputeProgram> program_;
};

void setImageLoaderFile(RenderPass& pass, std::filesystem::path file) {
  auto* loader = dynamic_cast<ImageLoader*>(&pass);
  if (!loader) {
    throw Error("pass '" + pass.name() + "' is a " + pass.type() +
                ", not an ImageLoader; cannot set its file to " + file.string());
  }
  loader->setFile(std::move(file));
}

void registerImageLoader(PassRegistry& registry) {
  registry.add<ImageLoader>("ImageLoader",
                            "An image file (EXR linear; PNG/JPEG sRGB-decoded) as an rgba32f "
                            "source of the graph's size; the host sets the file with "
                            "setImageLoaderFile().");
}

}  // namespace guidegraph
