// guidegraph-view --scene S --graph G [--width W --height H] [--validate] [--vsync] [--no-ui]
//                 [--scale 0.25..1] [--split G2] [--frames N [--screenshot STEM]]
// Opens the viewer (docs/viewer.md). With --frames it renders N frames and exits, writing
// STEM.exr and STEM.png of the displayed output when --screenshot is given.
#include <cstdio>
#include <string>

#include "guidegraph/device.h"
#include "guidegraph/error.h"
#include "viewer.h"

int main(int argc, char** argv) {
  using namespace guidegraph;
  viewer::ViewerOptions options;
  long frames = -1;
  std::string screenshot, output;
  try {
    for (int i = 1; i < argc; ++i) {
      std::string a = argv[i];
      auto value = [&]() -> std::string {
        if (i + 1 >= argc) throw Error(a + " needs a value");
        return argv[++i];
      };
      if (a == "--scene")
        options.scene = value();
      else if (a == "--graph")
        options.graph = value();
      else if (a == "--width")
        options.width = uint32_t(std::stoul(value()));
      else if (a == "--height")
        options.height = uint32_t(std::stoul(value()));
      else if (a == "--validate")
        options.validation = true;
      else if (a == "--vsync")
        options.vsync = true;
      else if (a == "--scale")
        options.renderScale = std::stof(value());
      else if (a == "--split")
        options.splitGraph = value();
      else if (a == "--no-ui")
        options.ui = false;
      else if (a == "--frames")
        frames = std::stol(value());
      else if (a == "--screenshot")
        screenshot = value();
      else if (a == "--output")
        output = value();
      else if (a == "--help" || a == "-h") {
        std::printf(
            "usage: guidegraph-view --scene S --graph G [--width W] [--height H] [--validate]\n"
            "       [--vsync] [--no-ui] [--scale 0.25..1] [--split G2] [--output pass.port]\n"
            "       [--frames N [--screenshot STEM]]\n");
        return 0;
      } else {
        throw Error("unknown argument '" + a + "' (see --help)");
      }
    }
    if (options.scene.empty() || options.graph.empty())
      throw Error("--scene and --graph are required (see --help)");
    viewer::Viewer v(options);
    if (!output.empty()) v.selectOutput(output);
    if (frames < 0) {
      v.run();
    } else {
      for (long f = 0; f < frames && v.frame(); ++f) {
      }
      if (!screenshot.empty()) v.screenshot(screenshot);
    }
    auto messages = v.device().validationMessages();
    for (const auto& m : messages)
      std::fprintf(stderr, "validation %s: %s\n", m.severity.c_str(), m.text.c_str());
    return messages.empty() ? 0 : 1;
  } catch (const std::exception& e) {
    std::fprintf(stderr, "guidegraph-view: %s\n", e.what());
    return 1;
  }
}
