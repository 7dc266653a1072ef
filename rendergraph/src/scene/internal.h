// Internal helpers shared by the scene loader's translation units. Not installed.
#pragma once

#include <cstdint>
#include <filesystem>
#include <span>
#include <string>
#include <vector>

#include "guidegraph/scene.h"

namespace guidegraph::detail {

struct DecodedImage {
  uint32_t width = 0;
  uint32_t height = 0;
  std::vector<uint8_t> rgba8;
};

// Decodes an encoded PNG/JPEG (any format OpenImageIO reads) held in memory into RGBA8,
// without premultiplying alpha. `formatHint` is a file name or extension used when the bytes
// carry no recognisable signature. Throws Error("<what>: ...") on failure.
DecodedImage decodeImageRgba8(std::span<const uint8_t> encoded, const std::string& formatHint,
                              const std::string& what);

// is_regular_file without exceptions: a name too long or unreadable is "not a file" (the
// caller's message names it), never a raw filesystem_error.
inline bool isRegularFile(const std::filesystem::path& path) {
  std::error_code ec;
  return std::filesystem::is_regular_file(path, ec);
}

// Prefix for messages about a file: its path as the caller spelled it.
inline std::string fileLabel(const std::filesystem::path& path) {
  return path.string();
}

// Fills in what depends on the final materials/geometry: emissive triangles and a fallback
// camera when no camera was given.
void finalizeScene(Scene& scene, bool haveCamera);

}  // namespace guidegraph::detail
