#include "compare.h"

#include <cstdio>
#include <filesystem>

#include "ErrorMeasure/error_measure.h"
#include "guidegraph/device.h"
#include "guidegraph/error.h"
#include "guidegraph/graph.h"
#include "guidegraph/image_io.h"
#include "guidegraph/registry.h"
#include "guidegraph/resource.h"
#include "guidegraph/shader.h"
#include "measurement.h"

namespace guidegraph::cli {

int compare(const CommonOptions& common, const std::string& ref, const std::string& test,
            const std::string& metric, const std::string& mapPath) {
  if (metric != "flip" && metric != "hdrflip" && metric != "relmse" && metric != "mse") {
    throw Error("--metric '" + metric + "': expected flip, hdrflip, relmse or mse");
  }
  // The graph runs at the images' size, so read both first to check they agree.
  Image reference = loadImage(ref), tested = loadImage(test);
  if (reference.width != tested.width || reference.height != tested.height) {
    throw Error(test + ": image is " + std::to_string(tested.width) + "x" +
                std::to_string(tested.height) + " but the reference " + ref + " is " +
                std::to_string(reference.width) + "x" + std::to_string(reference.height));
  }

  Device device(deviceOptions(common));
  PassRegistry registry;
  loadPlugins(registry, common);
  auto shaders = ShaderLibrary::createDefault();

  // Two loaders and the measurement between them; the loaders read the files as the graph is
  // built.
  GraphDesc desc;
  desc.file = "compare";
  desc.name = "compare";
  desc.addPass("test", "ImageLoader",
               {{"file", std::filesystem::absolute(test).lexically_normal().string()}});
  addErrorMeasurement(desc, {.test = "test.color",
                             .referencePass = "reference",
                             .referenceFile = ref,
                             .errorPass = "measure",
                             .errorParams = {{"metric", metric}},
                             .errorMap = true});
  GraphOptions options;
  options.width = reference.width;
  options.height = reference.height;
  Graph graph(device, registry, *shaders, desc, options);
  graph.execute();

  ErrorMetrics metrics =
      parseErrorMetrics(readBufferBytes(device, graph.buffer("measure.metrics")));
  std::printf("%.9g\n", metrics.value(metric));
  if (metrics.nonFinitePixels) {
    std::fprintf(stderr,
                 "compare: %llu pixel(s) with NaN or infinite values (see docs/error-metrics.md)\n",
                 static_cast<unsigned long long>(metrics.nonFinitePixels));
  }
  if (!mapPath.empty()) saveTexture(device, graph.texture("measure.errorMap"), mapPath);

  return reportValidation(device);
}

}  // namespace guidegraph::cli
