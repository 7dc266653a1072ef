// Texel formats the graph knows, and the two kinds of resource. Shaders name formats by their
// GLSL image format qualifier. No Vulkan here, so that graph descriptions can be read without
// it (toVkFormat is in resource.h).
#pragma once

#include <cstdint>
#include <optional>
#include <string_view>

namespace guidegraph {

enum class ResourceKind { Texture, Buffer };

enum class Format : uint8_t {
  Unknown,  // on an input: accepts any format
  RGBA32F,
  RGBA16F,
  RG32F,
  RG16F,
  R32F,
  R16F,
  RGBA8Unorm,
  R32Uint,
  RG32Uint,
  RGBA32Uint,
  D32F,
};

std::string_view formatName(Format format);
std::optional<Format> parseFormat(std::string_view name);
uint32_t bytesPerTexel(Format format);
uint32_t channelCount(Format format);
bool isFloatFormat(Format format);  // float or unorm: written to EXR/PNG as float
bool isDepthFormat(Format format);

}  // namespace guidegraph
