// The G-buffer's channels in one table, read by the GBuffer pass that writes them and by the
// passes that read them, so a channel's name, format and meaning are declared once.
#pragma once

#include <initializer_list>
#include <string>
#include <string_view>

#include "guidegraph/error.h"
#include "guidegraph/pass.h"

namespace guidegraph {

struct GBufferChannel {
  const char* name;
  Format format;
  const char* doc;
};

inline constexpr GBufferChannel kGBufferChannels[] = {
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

inline const GBufferChannel& gbufferChannel(std::string_view name) {
  for (const GBufferChannel& c : kGBufferChannels)
    if (name == c.name) return c;
  throw Error("no G-buffer channel named '" + std::string(name) + "'");
}

// Declares inputs named like G-buffer channels, with the channels' formats and docs.
inline void addGBufferInputs(Reflection& r, std::initializer_list<const char*> channels) {
  for (const char* name : channels) {
    const GBufferChannel& c = gbufferChannel(name);
    r.addInput(c.name, c.doc).format(c.format);
  }
}

}  // namespace guidegraph
