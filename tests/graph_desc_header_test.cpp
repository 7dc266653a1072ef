// graph_desc.h must stand on its own without Vulkan: tools that read or write graph files
// include only it. This file fails to compile if that changes.
#include "guidegraph/graph_desc.h"

#ifdef VK_VERSION_1_0
#error "guidegraph/graph_desc.h pulls in Vulkan; keep graph descriptions free of it"
#endif

#include <gtest/gtest.h>

namespace guidegraph::test {
namespace {

TEST(GraphDescHeader, ParsesWithoutVulkan) {
  GraphDesc desc = GraphDesc::parse(
      R"({ "passes": { "s": { "type": "TestPattern" } }, "outputs": ["s.color"] })", "g.json");
  ASSERT_EQ(desc.passes.size(), 1u);
  EXPECT_EQ(desc.passes[0].type, "TestPattern");
  EXPECT_EQ(desc.outputs[0].port, "color");
}

}  // namespace
}  // namespace guidegraph::test
