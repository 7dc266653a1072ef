// GraphDesc::parse on arbitrary bytes: only guidegraph::Error may come out (the sanitizers
// and libFuzzer report crashes, hangs, leaks and any other exception).
#include <cstdint>
#include <string>

#include "guidegraph/error.h"
#include "guidegraph/graph.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  std::string text(reinterpret_cast<const char*>(data), size);
  try {
    guidegraph::GraphDesc desc = guidegraph::GraphDesc::parse(text, "fuzz.json");
    // What the CLI does next with a parsed graph that does not need a device.
    for (const auto& pass : desc.passes) (void)pass.params.dump();
  } catch (const guidegraph::Error&) {
  }
  return 0;
}
