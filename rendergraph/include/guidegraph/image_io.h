// Image files through OpenImageIO: float EXR for HDR data, 8-bit PNG for display outputs.
#pragma once

#include <cstdint>
#include <filesystem>
#include <string>
#include <vector>

namespace guidegraph {

class Device;
class Texture;

struct Image {
  uint32_t width = 0;
  uint32_t height = 0;
  uint32_t channels = 0;
  std::vector<float> pixels;  // rows top first, interleaved channels
};

// The largest image any loader decodes (files, glTF textures, environment maps): checked
// against the size a file claims before any pixel memory is allocated.
constexpr uint32_t kMaxImageSide = 16384;
constexpr uint64_t kMaxImagePixels = uint64_t(1) << 26;  // e.g. 8192x8192
// Throws Error("<what>: image claims WxH ...") when the claimed size is empty or over the limits.
void checkImageSize(const std::string& what, int64_t width, int64_t height, int64_t channels);

// Writes `bytes` to a temporary name in the file's folder, then renames it over `file`: a
// reader (or a crash, or a signal) never sees a half-written file under the final name.
// Throws Error naming the file.
void writeFileAtomically(const std::filesystem::path& file, const std::string& bytes);

// Writes by extension (atomically, as above): .exr as 32-bit float, .png as 8-bit (values clamped
// to [0,1], taken as already display-encoded). Throws guidegraph::Error naming the file.
void saveImage(const std::filesystem::path& file, const Image& image);
// Grey+alpha files come back as RGBA (grey copied to r, g and b).
Image loadImage(const std::filesystem::path& file);

// Reads back a texture and saves it.
void saveTexture(Device& device, Texture& texture, const std::filesystem::path& file);

}  // namespace guidegraph
