#include "guidegraph/image_io.h"

#include <OpenImageIO/imageio.h>
#include <unistd.h>

#include <algorithm>
#include <atomic>
#include <cmath>
#include <fstream>

#include "guidegraph/error.h"
#include "guidegraph/resource.h"

namespace guidegraph {

void checkImageSize(const std::string& what, int64_t width, int64_t height, int64_t channels) {
  if (width <= 0 || height <= 0 || channels <= 0)
    throw Error(what + ": image has no pixels (claims " + std::to_string(width) + "x" +
                std::to_string(height) + " with " + std::to_string(channels) + " channels)");
  if (width > kMaxImageSide || height > kMaxImageSide ||
      uint64_t(width) * uint64_t(height) > kMaxImagePixels || channels > 64)
    throw Error(what + ": image claims " + std::to_string(width) + "x" + std::to_string(height) +
                " with " + std::to_string(channels) + " channels; the limit is " +
                std::to_string(kMaxImageSide) + " per side, " + std::to_string(kMaxImagePixels) +
                " pixels and 64 channels");
}

namespace {

// ".name.tmp-PID-N.ext" beside `file`: same folder (so rename is atomic), hidden, and with the
// extension kept last (OpenImageIO picks the writer by it).
std::filesystem::path temporaryName(const std::filesystem::path& file) {
  static std::atomic<unsigned> counter{0};
  std::string name = "." + file.stem().string() + ".tmp-" + std::to_string(::getpid()) + "-" +
                     std::to_string(counter++) + file.extension().string();
  return file.parent_path() / name;
}

void replaceWith(const std::filesystem::path& temporary, const std::filesystem::path& file) {
  std::error_code ec;
  std::filesystem::rename(temporary, file, ec);
  if (ec) {
    std::filesystem::remove(temporary, ec);
    throw Error(file.string() + ": cannot write: " + ec.message());
  }
}

}  // namespace

void writeFileAtomically(const std::filesystem::path& file, const std::string& bytes) {
  std::error_code ec;
  if (file.has_parent_path()) std::filesystem::create_directories(file.parent_path(), ec);
  if (ec) throw Error(file.string() + ": cannot create its folder: " + ec.message());
  std::filesystem::path temporary = temporaryName(file);
  {
    std::ofstream out(temporary, std::ios::binary);
    out << bytes;
    out.flush();
    if (!out) {
      std::filesystem::remove(temporary, ec);
      throw Error(file.string() + ": cannot write");
    }
  }
  replaceWith(temporary, file);
}

void saveImage(const std::filesystem::path& file, const Image& image) {
  if (image.pixels.size() != size_t(image.width) * image.height * image.channels) {
    throw Error(file.string() + ": image data does not match its size");
  }
  std::string ext = file.extension().string();
  std::transform(ext.begin(), ext.end(), ext.begin(), ::tolower);
  bool png = ext == ".png";
  if (!png && ext != ".exr") throw Error(file.string() + ": expected a .exr or .png file name");
  std::error_code ec;
  if (file.has_parent_path()) std::filesystem::create_directories(file.parent_path(), ec);
  if (ec) throw Error(file.string() + ": cannot create its folder: " + ec.message());
  const std::filesystem::path temporary = temporaryName(file);

  auto out = OIIO::ImageOutput::create(file.string());
  if (!out) throw Error(file.string() + ": " + OIIO::geterror());
  OIIO::ImageSpec spec(int(image.width), int(image.height), int(image.channels),
                       png ? OIIO::TypeDesc::UINT8 : OIIO::TypeDesc::FLOAT);
  if (image.channels == 4) spec.alpha_channel = 3;
  // Our pixels are never premultiplied: keep OIIO from dividing colour by alpha on write.
  spec.attribute("oiio:UnassociatedAlpha", 1);
  if (!out->open(temporary.string(), spec)) {
    std::filesystem::remove(temporary, ec);
    throw Error(file.string() + ": " + out->geterror());
  }
  bool ok;
  if (png) {
    std::vector<uint8_t> bytes(image.pixels.size());
    for (size_t i = 0; i < bytes.size(); ++i) {
      float v = image.pixels[i];
      bytes[i] = uint8_t(std::lround(std::isfinite(v) ? std::clamp(v, 0.0f, 1.0f) * 255.0f : 0.0f));
    }
    ok = out->write_image(OIIO::TypeDesc::UINT8, bytes.data());
  } else {
    ok = out->write_image(OIIO::TypeDesc::FLOAT, image.pixels.data());
  }
  if (!out->close() || !ok) {
    std::string reason = out->geterror();
    std::filesystem::remove(temporary, ec);
    throw Error(file.string() + ": " + reason);
  }
  replaceWith(temporary, file);
}

Image loadImage(const std::filesystem::path& file) {
  std::error_code ec;
  if (!std::filesystem::exists(file, ec)) throw Error(file.string() + ": image file not found");
  if (std::filesystem::is_regular_file(file, ec) && std::filesystem::file_size(file, ec) == 0)
    throw Error(file.string() + ": image file is empty (0 bytes)");
  OIIO::ImageSpec config;
  config.attribute("oiio:UnassociatedAlpha", 1);  // return colour as stored, not premultiplied
  auto in = OIIO::ImageInput::open(file.string(), &config);
  if (!in) throw Error(file.string() + ": cannot read image: " + OIIO::geterror());
  const OIIO::ImageSpec& spec = in->spec();
  checkImageSize(file.string(), spec.width, spec.height, spec.nchannels);
  Image image;
  image.width = uint32_t(spec.width);
  image.height = uint32_t(spec.height);
  image.channels = uint32_t(spec.nchannels);
  image.pixels.resize(size_t(image.width) * image.height * image.channels);
  if (!in->read_image(0, 0, 0, spec.nchannels, OIIO::TypeDesc::FLOAT, image.pixels.data())) {
    throw Error(file.string() + ": cannot decode image: " + in->geterror());
  }
  // Grey+alpha (PNG "GA", or any two channels the file marks as alpha second): RGBA, so no
  // reader takes alpha for green.
  if (image.channels == 2 && spec.alpha_channel == 1) {
    size_t count = size_t(image.width) * image.height;
    std::vector<float> rgba(count * 4);
    for (size_t i = 0; i < count; ++i) {
      rgba[4 * i] = rgba[4 * i + 1] = rgba[4 * i + 2] = image.pixels[2 * i];
      rgba[4 * i + 3] = image.pixels[2 * i + 1];
    }
    image.pixels = std::move(rgba);
    image.channels = 4;
  }
  return image;
}

void saveTexture(Device& device, Texture& texture, const std::filesystem::path& file) {
  Image image;
  image.width = texture.width;
  image.height = texture.height;
  image.channels = channelCount(texture.format);
  image.pixels = readTexture(device, texture);
  // EXR and PNG readers expect 1, 3 or 4 channels; pad two-channel data with a zero blue.
  if (image.channels == 2) {
    std::vector<float> rgb(size_t(image.width) * image.height * 3, 0.0f);
    for (size_t i = 0; i < size_t(image.width) * image.height; ++i) {
      rgb[3 * i] = image.pixels[2 * i];
      rgb[3 * i + 1] = image.pixels[2 * i + 1];
    }
    image.pixels = std::move(rgb);
    image.channels = 3;
  }
  saveImage(file, image);
}

}  // namespace guidegraph
