// Environment map loading (equirectangular .hdr / .exr through OpenImageIO).

#include <OpenImageIO/imageio.h>

#include <cmath>

#include "guidegraph/image_io.h"
#include "guidegraph/scene.h"
#include "internal.h"

namespace guidegraph {

EnvironmentMap loadEnvironmentMap(const std::filesystem::path& path) {
  const std::string label = detail::fileLabel(path);
  if (!detail::isRegularFile(path)) throw Error(label + ": file not found");

  auto input = OIIO::ImageInput::open(path.string());
  if (!input) throw Error(label + ": cannot read environment map: " + OIIO::geterror());
  const OIIO::ImageSpec& spec = input->spec();
  checkImageSize(label + ": environment map", spec.width, spec.height, spec.nchannels);

  int channels = std::min(spec.nchannels, 3);
  size_t pixelCount = static_cast<size_t>(spec.width) * spec.height;
  std::vector<float> pixels(pixelCount * channels);
  if (!input->read_image(0, 0, 0, channels, OIIO::TypeDesc::FLOAT, pixels.data()))
    throw Error(label + ": cannot read environment map: " + input->geterror());

  EnvironmentMap env;
  env.path = path;
  env.width = static_cast<uint32_t>(spec.width);
  env.height = static_cast<uint32_t>(spec.height);
  env.rgb.resize(pixelCount * 3);
  for (size_t i = 0; i < pixelCount; ++i) {
    for (int c = 0; c < 3; ++c) {
      // Grey and two-channel maps replicate their first channel.
      float v = pixels[i * channels + (channels >= 3 ? c : 0)];
      if (!std::isfinite(v))
        throw Error(label + ": environment map has a non-finite texel at (" +
                    std::to_string(i % spec.width) + ", " + std::to_string(i / spec.width) + ")");
      // Negative radiance (from lossy conversions) would break importance sampling.
      env.rgb[i * 3 + c] = std::max(v, 0.0f);
    }
  }
  return env;
}

}  // namespace guidegraph
