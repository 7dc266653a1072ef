// The image loaders on arbitrary bytes: glTF's in-memory decoder (PNG, JPEG) and the file
// loaders (loadImage for EXR/HDR/PNG files, loadEnvironmentMap), chosen by the first bytes.
#include <cstdint>
#include <cstring>
#include <span>

#include "fuzz_common.h"
#include "guidegraph/error.h"
#include "guidegraph/image_io.h"
#include "guidegraph/scene.h"
#include "internal.h"  // rendergraph/scene/src: detail::decodeImageRgba8

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  using namespace guidegraph;
  auto starts = [&](const char* magic, size_t n) {
    return size >= n && std::memcmp(data, magic, n) == 0;
  };
  try {
    if (starts("\x76\x2f\x31\x01", 4)) {  // OpenEXR
      loadImage(fuzz::writeInput("input.exr", data, size));
      loadEnvironmentMap(fuzz::writeInput("input.exr", data, size));
    } else if (starts("#?", 2)) {  // Radiance HDR
      loadEnvironmentMap(fuzz::writeInput("input.hdr", data, size));
    } else {
      detail::decodeImageRgba8(std::span<const uint8_t>(data, size), "image/png", "fuzz");
      loadImage(fuzz::writeInput("input.png", data, size));
    }
  } catch (const Error&) {
  }
  return 0;
}
