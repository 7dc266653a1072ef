#include "guidegraph/format.h"
#include "guidegraph/resource.h"

#include <array>

namespace guidegraph {
namespace {

struct FormatInfo {
  Format format;
  std::string_view name;
  VkFormat vk;
  uint32_t bytes;
  uint32_t channels;
  bool floatLike;
};

constexpr std::array<FormatInfo, 12> kFormats = {{
    {Format::Unknown, "unknown", VK_FORMAT_UNDEFINED, 0, 0, false},
    {Format::RGBA32F, "rgba32f", VK_FORMAT_R32G32B32A32_SFLOAT, 16, 4, true},
    {Format::RGBA16F, "rgba16f", VK_FORMAT_R16G16B16A16_SFLOAT, 8, 4, true},
    {Format::RG32F, "rg32f", VK_FORMAT_R32G32_SFLOAT, 8, 2, true},
    {Format::RG16F, "rg16f", VK_FORMAT_R16G16_SFLOAT, 4, 2, true},
    {Format::R32F, "r32f", VK_FORMAT_R32_SFLOAT, 4, 1, true},
    {Format::R16F, "r16f", VK_FORMAT_R16_SFLOAT, 2, 1, true},
    {Format::RGBA8Unorm, "rgba8", VK_FORMAT_R8G8B8A8_UNORM, 4, 4, true},
    {Format::R32Uint, "r32ui", VK_FORMAT_R32_UINT, 4, 1, false},
    {Format::RG32Uint, "rg32ui", VK_FORMAT_R32G32_UINT, 8, 2, false},
    {Format::RGBA32Uint, "rgba32ui", VK_FORMAT_R32G32B32A32_UINT, 16, 4, false},
    {Format::D32F, "d32f", VK_FORMAT_D32_SFLOAT, 4, 1, true},
}};

const FormatInfo& info(Format format) {
  return kFormats[static_cast<size_t>(format)];
}

}  // namespace

std::string_view formatName(Format format) {
  return info(format).name;
}

std::optional<Format> parseFormat(std::string_view name) {
  for (const FormatInfo& f : kFormats) {
    if (f.name == name) return f.format;
  }
  return std::nullopt;
}

VkFormat toVkFormat(Format format) {
  return info(format).vk;
}
uint32_t bytesPerTexel(Format format) {
  return info(format).bytes;
}
uint32_t channelCount(Format format) {
  return info(format).channels;
}
bool isFloatFormat(Format format) {
  return info(format).floatLike;
}
bool isDepthFormat(Format format) {
  return format == Format::D32F;
}

}  // namespace guidegraph
