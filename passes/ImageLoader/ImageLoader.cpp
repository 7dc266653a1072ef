// An image file as a graph source: its `file` parameter names it (graph JSON, --param or
// Graph::setParam). The pass loads it at compile, and again at execute when the parameter has
// changed since; it keeps the decoded pixels in a host-visible buffer and copies them into
// its output each frame (the output may be a transient, aliased texture).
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

class ImageLoader : public RenderPass {
 public:
  static ParamSchema schema() {
    ParamSchema s;
    s.addPath("file", "",
              "the image: EXR, HDR, PFM as linear RGB, other formats (PNG, JPEG, ...) "
              "sRGB-decoded; one channel is grey, a missing alpha 1; the graph's size");
    return s;
  }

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
    previous_.reset();
    loaded_.clear();
    // Loaded now, so a missing or mis-sized file fails when the graph is built.
    std::string file = params().getString("file");
    if (!file.empty()) load(file);
  }

  void execute(ExecuteContext& ctx) override {
    std::string file = params().getString("file");
    if (file.empty()) {
      throw Error("ImageLoader '" + name() +
                  "': parameter 'file' is not set (set it in the graph or with setParam)");
    }
    if (file != loaded_) load(file);  // changed by Graph::setParam since the last frame
    program_->setConstant("width", ctx.width);
    program_->setConstant("height", ctx.height);
    program_->set("pixels", pixels_->buffer());
    ctx.bind(*program_);
    program_->dispatch(ctx.cmd, ctx.width, ctx.height);
  }

 private:
  void load(const std::string& file) {
    std::string where = "ImageLoader '" + name() + "': parameter 'file': ";
    Image image;
    try {
      image = loadImage(file);
    } catch (const Error& e) {
      throw Error(where + e.what());  // loadImage names the file and what is wrong
    }
    if (image.width != width_ || image.height != height_) {
      throw Error(where + file + ": image is " + std::to_string(image.width) + "x" +
                  std::to_string(image.height) + " but the graph runs at " +
                  std::to_string(width_) + "x" + std::to_string(height_));
    }
    std::vector<float> rgba = toLinearRgba(image, storesLinear(file));
    auto pixels =
        std::make_unique<HostBuffer>(*device_, rgba.size() * sizeof(float), name() + ".pixels");
    pixels->write(std::span<const float>(rgba));
    // A frame still in flight may read the buffer being replaced: it is kept until the next
    // reload, by which time that frame has finished.
    previous_ = std::move(pixels_);
    pixels_ = std::move(pixels);
    loaded_ = file;
  }

  Device* device_ = nullptr;
  uint32_t width_ = 0, height_ = 0;
  std::string loaded_;  // the file pixels_ holds
  std::unique_ptr<HostBuffer> pixels_, previous_;
  std::unique_ptr<ComputeProgram> program_;
};

}  // namespace

void registerImageLoader(PassRegistry& registry) {
  registry.add<ImageLoader>("ImageLoader",
                            "An image file (EXR linear; PNG/JPEG sRGB-decoded) as an rgba32f "
                            "source of the graph's size, read from its `file` parameter.");
}

}  // namespace guidegraph
