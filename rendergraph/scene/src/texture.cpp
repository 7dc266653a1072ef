// SceneTexture decoding (OpenImageIO) and packing into a layered atlas.

#include <OpenImageIO/filesystem.h>
#include <OpenImageIO/imageio.h>

#include <algorithm>
#include <array>
#include <cmath>
#include <cstring>

#include "guidegraph/image_io.h"
#include "guidegraph/scene.h"
#include "internal.h"

namespace guidegraph {
namespace detail {
namespace {

// OpenImageIO picks its reader by format name, so recognise the two formats glTF allows by
// their signatures rather than trusting mimeType or URI; fall back to the hint for others.
std::string formatFor(std::span<const uint8_t> bytes, const std::string& formatHint) {
  static constexpr std::array<uint8_t, 8> kPngSignature = {0x89, 'P',  'N',  'G',
                                                           '\r', '\n', 0x1a, '\n'};
  if (bytes.size() >= kPngSignature.size() &&
      std::equal(kPngSignature.begin(), kPngSignature.end(), bytes.begin()))
    return "png";
  if (bytes.size() >= 3 && bytes[0] == 0xff && bytes[1] == 0xd8 && bytes[2] == 0xff) return "jpeg";
  if (formatHint.rfind("image/", 0) == 0) return formatHint.substr(6);  // a mimeType
  std::string ext = std::filesystem::path(formatHint).extension().string();
  return ext.size() > 1 ? ext.substr(1) : "png";
}

// Expands 1-4 channel 8-bit pixels to RGBA (grey -> rgb, missing alpha -> opaque).
std::vector<uint8_t> expandToRgba(const std::vector<uint8_t>& pixels, size_t pixelCount,
                                  int channels) {
  std::vector<uint8_t> rgba(pixelCount * 4);
  for (size_t i = 0; i < pixelCount; ++i) {
    const uint8_t* src = &pixels[i * channels];
    uint8_t* dst = &rgba[i * 4];
    switch (channels) {
      case 1:
        dst[0] = dst[1] = dst[2] = src[0];
        dst[3] = 255;
        break;
      case 2:
        dst[0] = dst[1] = dst[2] = src[0];
        dst[3] = src[1];
        break;
      case 3:
        std::memcpy(dst, src, 3);
        dst[3] = 255;
        break;
      default:
        std::memcpy(dst, src, 4);
        break;
    }
  }
  return rgba;
}

}  // namespace

DecodedImage decodeImageRgba8(std::span<const uint8_t> encoded, const std::string& formatHint,
                              const std::string& what) {
  if (encoded.empty()) throw Error(what + ": image data is empty");
  OIIO::Filesystem::IOMemReader reader(encoded.data(), encoded.size());
  OIIO::ImageSpec config;
  // Keep the bytes exactly as stored: OIIO would otherwise premultiply PNG alpha.
  config.attribute("oiio:UnassociatedAlpha", 1);
  std::string format = formatFor(encoded, formatHint);
  // Created from the bare format name: given a file name, OIIO would try to open that file.
  auto input = OIIO::ImageInput::create(format);
  if (!input) throw Error(what + ": cannot decode image: " + OIIO::geterror());
  OIIO::ImageSpec spec;
  if (!input->set_ioproxy(&reader) || !input->open("embedded." + format, spec, config))
    throw Error(what + ": cannot decode image: " + input->geterror());
  checkImageSize(what, spec.width, spec.height, spec.nchannels);
  int channels = std::min(spec.nchannels, 4);
  size_t pixelCount = static_cast<size_t>(spec.width) * spec.height;
  std::vector<uint8_t> pixels(pixelCount * channels);
  if (!input->read_image(0, 0, 0, channels, OIIO::TypeDesc::UINT8, pixels.data()))
    throw Error(what + ": cannot decode image: " + input->geterror());

  DecodedImage image;
  image.width = static_cast<uint32_t>(spec.width);
  image.height = static_cast<uint32_t>(spec.height);
  image.rgba8 = expandToRgba(pixels, pixelCount, channels);
  return image;
}

}  // namespace detail

namespace {

float srgbToLinear(float c) {
  return c <= 0.04045f ? c / 12.92f : std::pow((c + 0.055f) / 1.055f, 2.4f);
}

float linearToSrgb(float c) {
  return c <= 0.0031308f ? 12.92f * c : 1.055f * std::pow(c, 1.0f / 2.4f) - 0.055f;
}

uint8_t toByte(float c) {
  return static_cast<uint8_t>(std::lround(std::clamp(c, 0.0f, 1.0f) * 255.0f));
}

// Source texels (and weights, summing to one) that contribute to each destination texel along
// one axis. Shrinking integrates the destination texel's footprint (box filter) so no source
// texel is skipped; enlarging interpolates linearly between texel centres.
struct FilterTaps {
  std::vector<uint32_t> first;  // dst + 1 offsets into taps
  std::vector<std::pair<uint32_t, float>> taps;
};

FilterTaps computeTaps(uint32_t srcSize, uint32_t dstSize) {
  FilterTaps f;
  f.first.reserve(dstSize + 1);
  double scale = static_cast<double>(srcSize) / dstSize;
  for (uint32_t i = 0; i < dstSize; ++i) {
    f.first.push_back(static_cast<uint32_t>(f.taps.size()));
    if (dstSize < srcSize) {
      double begin = i * scale, end = (i + 1) * scale;
      for (auto j = static_cast<uint32_t>(begin); j < srcSize && j < end; ++j) {
        double overlap = std::min<double>(end, j + 1.0) - std::max<double>(begin, j);
        if (overlap > 0.0) f.taps.emplace_back(j, static_cast<float>(overlap / scale));
      }
    } else {
      double x = (i + 0.5) * scale - 0.5;
      double x0 = std::floor(x);
      float frac = static_cast<float>(x - x0);
      auto clampIndex = [&](double j) {
        return static_cast<uint32_t>(std::clamp<double>(j, 0.0, srcSize - 1.0));
      };
      f.taps.emplace_back(clampIndex(x0), 1.0f - frac);
      if (frac > 0.0f) f.taps.emplace_back(clampIndex(x0 + 1.0), frac);
    }
  }
  f.first.push_back(static_cast<uint32_t>(f.taps.size()));
  return f;
}

uint32_t nextPowerOfTwo(uint32_t v) {
  uint32_t p = 1;
  while (p < v && p < (1u << 31)) p <<= 1;
  return p;
}

uint32_t previousPowerOfTwo(uint32_t v) {
  uint32_t p = 1;
  while (p * 2 <= v && p < (1u << 31)) p <<= 1;
  return p;
}

}  // namespace

std::vector<uint8_t> resizeRgba8(std::span<const uint8_t> rgba8, uint32_t width, uint32_t height,
                                 uint32_t newWidth, uint32_t newHeight, bool srgb) {
  if (rgba8.size() != static_cast<size_t>(width) * height * 4)
    throw Error("resizeRgba8: expected " + std::to_string(size_t(width) * height * 4) +
                " bytes, got " + std::to_string(rgba8.size()));
  if (width == 0 || height == 0 || newWidth == 0 || newHeight == 0)
    throw Error("resizeRgba8: image sizes must be non-zero");
  if (width == newWidth && height == newHeight) return {rgba8.begin(), rgba8.end()};

  // Filter in linear space: averaging sRGB-encoded bytes darkens high-contrast detail.
  std::array<float, 256> decode;
  for (int i = 0; i < 256; ++i) decode[i] = srgb ? srgbToLinear(i / 255.0f) : i / 255.0f;
  std::array<float, 256> decodeAlpha;
  for (int i = 0; i < 256; ++i) decodeAlpha[i] = i / 255.0f;

  FilterTaps horizontal = computeTaps(width, newWidth);
  FilterTaps vertical = computeTaps(height, newHeight);

  // Horizontal pass: height rows of newWidth texels.
  std::vector<float> rows(static_cast<size_t>(newWidth) * height * 4, 0.0f);
  for (uint32_t y = 0; y < height; ++y) {
    const uint8_t* srcRow = &rgba8[static_cast<size_t>(y) * width * 4];
    float* dstRow = &rows[static_cast<size_t>(y) * newWidth * 4];
    for (uint32_t x = 0; x < newWidth; ++x) {
      for (uint32_t k = horizontal.first[x]; k < horizontal.first[x + 1]; ++k) {
        auto [sx, w] = horizontal.taps[k];
        const uint8_t* s = &srcRow[sx * 4];
        for (int c = 0; c < 3; ++c) dstRow[x * 4 + c] += w * decode[s[c]];
        dstRow[x * 4 + 3] += w * decodeAlpha[s[3]];
      }
    }
  }

  // Vertical pass, then re-encode.
  std::vector<uint8_t> out(static_cast<size_t>(newWidth) * newHeight * 4);
  std::vector<float> accum(static_cast<size_t>(newWidth) * 4);
  for (uint32_t y = 0; y < newHeight; ++y) {
    std::fill(accum.begin(), accum.end(), 0.0f);
    for (uint32_t k = vertical.first[y]; k < vertical.first[y + 1]; ++k) {
      auto [sy, w] = vertical.taps[k];
      const float* srcRow = &rows[static_cast<size_t>(sy) * newWidth * 4];
      for (size_t i = 0; i < accum.size(); ++i) accum[i] += w * srcRow[i];
    }
    uint8_t* dstRow = &out[static_cast<size_t>(y) * newWidth * 4];
    for (uint32_t x = 0; x < newWidth; ++x) {
      for (int c = 0; c < 3; ++c) {
        float v = accum[x * 4 + c];
        dstRow[x * 4 + c] = toByte(srgb ? linearToSrgb(std::max(v, 0.0f)) : v);
      }
      dstRow[x * 4 + 3] = toByte(accum[x * 4 + 3]);
    }
  }
  return out;
}

TextureAtlas packTextureAtlas(std::span<const SceneTexture> textures, uint32_t maxLayerSize) {
  if (maxLayerSize == 0) throw Error("packTextureAtlas: maxLayerSize must be positive");
  uint32_t largest = 1;
  for (const SceneTexture& t : textures) largest = std::max({largest, t.width, t.height});

  TextureAtlas atlas;
  atlas.layerSize = std::min(nextPowerOfTwo(largest), previousPowerOfTwo(maxLayerSize));
  atlas.layerCount = std::max<uint32_t>(1, static_cast<uint32_t>(textures.size()));
  size_t layerBytes = static_cast<size_t>(atlas.layerSize) * atlas.layerSize * 4;
  // Start white so empty (not loaded) textures and the placeholder layer read as "no effect".
  atlas.texels.assign(layerBytes * atlas.layerCount, 255);
  atlas.srgbLayers.assign(atlas.layerCount, 0);

  for (uint32_t i = 0; i < textures.size(); ++i) {
    const SceneTexture& t = textures[i];
    atlas.layerOfTexture.push_back(i);
    atlas.srgbLayers[i] = t.srgb ? 1 : 0;
    if (t.width == 0 || t.height == 0 || t.rgba8.empty()) continue;
    std::vector<uint8_t> layer =
        resizeRgba8(t.rgba8, t.width, t.height, atlas.layerSize, atlas.layerSize, t.srgb);
    std::copy(layer.begin(), layer.end(), atlas.texels.begin() + layerBytes * i);
  }
  return atlas;
}

}  // namespace guidegraph
