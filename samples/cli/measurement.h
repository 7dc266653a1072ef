// The passes a bench appends to a loaded graph to measure one of its images against a
// reference file: an ImageLoader of the reference, an ErrorMeasure and, optionally, a tone-mapped
// view. One builder for compare, bench-quality and bench-flicker, so they name things alike.
#pragma once

#include <string>

#include "guidegraph/params.h"

namespace guidegraph {
struct GraphDesc;
}

namespace guidegraph::cli {

struct MeasurementSpec {
  std::string test;                              // "pass.port" measured
  std::string referencePass = "benchReference";  // an ImageLoader, added if the graph lacks it
  std::string referenceFile;  // its `file` when not empty (else set with Graph::setParam)
  std::string errorPass;      // the ErrorMeasure added; its `metrics` become an output
  Json errorParams = Json::object();
  bool errorMap = false;    // also make the error map an output
  std::string displayPass;  // when not empty: a ToneMap of `test`, its output an output
  Json displayParams = Json::object();
};

// Adds the spec's passes, edges and outputs to `desc`; throws guidegraph::Error for names that
// are taken (or a reference pass that is not an ImageLoader).
void addErrorMeasurement(GraphDesc& desc, const MeasurementSpec& spec);

}  // namespace guidegraph::cli
