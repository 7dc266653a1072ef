// Shared by the ErrorMeasure tests: measures two image files with the ImageLoader and
// ErrorMeasure passes, as `guidegraph compare` does.
#pragma once

#include <filesystem>
#include <memory>
#include <string>

#include "ErrorMeasure/error_measure.h"
#include "ImageLoader/image_loader.h"
#include "guidegraph/image_io.h"
#include "guidegraph/resource.h"
#include "test_common.h"

namespace guidegraph::test {

// The graph: two loaders feeding ErrorMeasure, whose params are `paramsJson` (an object); the
// loaded images are outputs too, so that tests can read them.
inline std::string errorMeasureGraph(const std::string& paramsJson = "{}") {
  return R"({"passes": {"ref": {"type": "ImageLoader"}, "test": {"type": "ImageLoader"},
    "measure": {"type": "ErrorMeasure", "params": )" +
         paramsJson + R"(}},
    "edges": [["ref.color", "measure.reference"], ["test.color", "measure.test"]],
    "outputs": ["measure.errorMap", "measure.metrics", "ref.color", "test.color"]})";
}

class ErrorMeasureTest : public GraphTest {
 protected:
  // Measures `test` against `reference` (files of equal size) for one frame.
  ErrorMetrics measureFiles(const std::filesystem::path& reference,
                            const std::filesystem::path& test, uint32_t width, uint32_t height,
                            const std::string& paramsJson = "{}") {
    graph = makeGraph(errorMeasureGraph(paramsJson), width, height);
    graph->setParam("ref", "file", reference.string());
    graph->setParam("test", "file", test.string());
    graph->execute();
    return parseErrorMetrics(readBufferBytes(device, graph->buffer("measure.metrics")));
  }

  // Writes both images as EXR (linear, exact) under `dir` and measures them.
  ErrorMetrics measure(const Image& reference, const Image& test,
                       const std::string& paramsJson = "{}") {
    if (dir.empty()) dir = tempDir("error-measure");
    saveImage(dir / "reference.exr", reference);
    saveImage(dir / "test.exr", test);
    return measureFiles(dir / "reference.exr", dir / "test.exr", reference.width, reference.height,
                        paramsJson);
  }

  std::filesystem::path dir;
  std::unique_ptr<Graph> graph;
};

// A w x h RGB image with every pixel `rgb`.
inline Image uniformImage(uint32_t w, uint32_t h, float r, float g, float b) {
  Image image{w, h, 3, {}};
  for (uint32_t i = 0; i < w * h; ++i) image.pixels.insert(image.pixels.end(), {r, g, b});
  return image;
}

}  // namespace guidegraph::test
