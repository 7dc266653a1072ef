// loadGltf on arbitrary bytes, as .glb when they start with the binary magic, else as .gltf;
// embedded (data URI) images are decoded too.
#include <cstdint>
#include <cstring>

#include "fuzz_common.h"
#include "guidegraph/error.h"
#include "guidegraph/scene.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  using namespace guidegraph;
  bool binary = size >= 4 && std::memcmp(data, "glTF", 4) == 0;
  auto file = fuzz::writeInput(binary ? "input.glb" : "input.gltf", data, size);
  try {
    Scene scene = loadGltf(file);
    (void)scene.triangleCount();
  } catch (const Error&) {
  }
  return 0;
}
