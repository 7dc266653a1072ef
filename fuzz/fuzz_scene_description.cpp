// A scene description (*.scene.json) next to the shipped scenes' folders: the bytes are the
// description; the glTF files it names are the real ones, loaded without textures and
// environment maps (whose loaders have fuzz_gltf and fuzz_image).
#include <cstdint>
#include <filesystem>

#include "fuzz_common.h"
#include "guidegraph/error.h"
#include "guidegraph/scene.h"

#ifndef GUIDEGRAPH_SCENES_DIR
#error "GUIDEGRAPH_SCENES_DIR must name samples/scenes"
#endif

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  using namespace guidegraph;
  static const bool linked = [] {
    // The shipped scene folders beside the input, so seeds that name them load them.
    for (const auto& entry : std::filesystem::directory_iterator(GUIDEGRAPH_SCENES_DIR)) {
      if (entry.is_directory()) {
        std::error_code ec;
        std::filesystem::create_directory_symlink(entry.path(),
                                                  fuzz::scratch() / entry.path().filename(), ec);
      }
    }
    return true;
  }();
  (void)linked;
  auto file = fuzz::writeInput("input.scene.json", data, size);
  try {
    LoadOptions options;
    options.loadTextures = false;
    options.loadEnvironmentMap = false;
    Scene scene = loadScene(file, options);
    (void)scene.cameraAt(0.5f);
  } catch (const Error&) {
  }
  return 0;
}
