// graph_desc.h must stand on its own without Vulkan: tools that read or write graph files
// include only it. This file fails to compile if that changes.
#include "guidegraph/graph_desc.h"

#ifdef VK_VERSION_1_0
#error "guidegraph/graph_desc.h pulls in Vulkan; keep graph descriptions free of it"
#endif

#include <gtest/gtest.h>

#include <string>

#include "guidegraph/error.h"

namespace guidegraph::test {
namespace {

TEST(GraphDescHeader, ParsesWithoutVulkan) {
  GraphDesc desc = GraphDesc::parse(
      R"({ "passes": { "s": { "type": "TestPattern" } }, "outputs": ["s.color"] })", "g.json");
  ASSERT_EQ(desc.passes.size(), 1u);
  EXPECT_EQ(desc.passes[0].type, "TestPattern");
  EXPECT_EQ(desc.outputs[0].port, "color");
}

// The message of the guidegraph::Error that `f` throws ("" if none).
template <typename F>
std::string errorOf(F f) {
  try {
    f();
  } catch (const Error& e) {
    return e.what();
  }
  return "";
}

TEST(GraphDescBuilding, AddsPassesEdgesHistoryAndOutputs) {
  GraphDesc desc = GraphDesc::parse(
      R"({ "passes": { "s": { "type": "TestPattern" } }, "outputs": ["s.color"] })", "g.json");
  desc.addPass("acc", "Accumulate", {{"maxFrames", 4}});
  desc.addEdge("s.color", "acc.input");
  desc.addHistoryEdge("acc.output", "acc.input");
  desc.markOutput("acc.output");
  desc.markOutput("acc.output");  // marking twice keeps one output
  ASSERT_NE(desc.findPass("acc"), nullptr);
  EXPECT_EQ(desc.findPass("acc")->params["maxFrames"], 4);
  EXPECT_EQ(desc.findPass("acc")->path, "passes.acc");
  EXPECT_EQ(desc.edges.back().toPass, "acc");
  EXPECT_EQ(desc.history.back().path, "history[0]");
  EXPECT_EQ(desc.outputs.size(), 2u);
}

TEST(GraphDescBuilding, NamesAreCheckedWithTheFileAndPath) {
  GraphDesc desc = GraphDesc::parse(
      R"({ "passes": { "s": { "type": "TestPattern" } }, "outputs": ["s.color"] })", "g.json");
  EXPECT_EQ(errorOf([&] { desc.addPass("s", "ToneMap"); }),
            "g.json: passes.s: duplicate pass name (each pass is declared once)");
  EXPECT_EQ(errorOf([&] { desc.addPass("a-b", "ToneMap"); }),
            "g.json: passes.a-b: pass names must be identifiers ([A-Za-z_][A-Za-z0-9_]*)");
  EXPECT_NE(errorOf([&] { desc.addPass("imports", "ToneMap"); }).find("reserved"),
            std::string::npos);
  EXPECT_EQ(errorOf([&] { desc.addPass("t", ""); }),
            "g.json: passes.t.type: missing (expected a pass type name)");
  EXPECT_EQ(errorOf([&] { desc.addPass("t", "ToneMap", Json::array()); }),
            "g.json: passes.t.params: expected an object, got an array");
  EXPECT_EQ(errorOf([&] { desc.markOutput("nodot"); }),
            "g.json: outputs[1]: expected \"pass.port\", got \"nodot\"");
  EXPECT_EQ(errorOf([&] { desc.addHistoryEdge("s.color", "x"); }),
            "g.json: history[0][1]: expected \"pass.port\", got \"x\"");
}

}  // namespace
}  // namespace guidegraph::test
