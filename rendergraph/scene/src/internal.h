// Internal helpers shared by the scene loader's translation units. Not installed.
#pragma once

#include <cstdint>
#include <filesystem>
#include <span>
#include <string>
#include <vector>

#include "guidegraph/scene.h"

namespace guidegraph::detail {

// Elements of a glTF accessor (or of a decoded compressed view) are allocated from a count
// the file claims, so that count is bounded.
inline constexpr size_t kMaxAccessorCount = size_t(1) << 28;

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

// Reads a glTF file into a Scene without the defaults finalizeScene adds (a scene description
// may still bring its own camera and lights).
Scene importGltf(const std::filesystem::path& path, const LoadOptions& options);

// Fills in what depends on the final materials, geometry and lights: emissive triangles, and
// the defaults, each announced in Scene::warnings: a camera framing the bounds from outside
// when none was given, a neutral white environment when nothing emits light.
void finalizeScene(Scene& scene, bool haveCamera);

}  // namespace guidegraph::detail
