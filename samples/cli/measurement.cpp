#include "measurement.h"

#include <filesystem>

#include "guidegraph/error.h"
#include "guidegraph/graph_desc.h"

namespace guidegraph::cli {

void addErrorMeasurement(GraphDesc& desc, const MeasurementSpec& spec) {
  if (const GraphDesc::Pass* existing = desc.findPass(spec.referencePass)) {
    if (existing->type != "ImageLoader") {
      throw Error(desc.file + ": pass '" + spec.referencePass + "' is a " + existing->type +
                  ", not the ImageLoader a measurement reads its reference from");
    }
  } else {
    desc.addPass(spec.referencePass, "ImageLoader");
  }
  if (!spec.referenceFile.empty()) {
    // Absolute: a relative path in a GraphDesc would be taken beside the graph file.
    desc.setParam(spec.referencePass, "file",
                  std::filesystem::absolute(spec.referenceFile).lexically_normal().string());
  }
  std::string reference = spec.referencePass + ".color";
  desc.addPass(spec.errorPass, "ErrorMeasure", spec.errorParams);
  desc.addEdge(reference, spec.errorPass + ".reference");
  desc.addEdge(spec.test, spec.errorPass + ".test");
  desc.markOutput(spec.errorPass + ".metrics");
  if (spec.errorMap) desc.markOutput(spec.errorPass + ".errorMap");
  if (!spec.displayPass.empty()) {
    desc.addPass(spec.displayPass, "ToneMap", spec.displayParams);
    desc.addEdge(spec.test, spec.displayPass + ".input");
    desc.markOutput(spec.displayPass + ".output");
  }
}

}  // namespace guidegraph::cli
