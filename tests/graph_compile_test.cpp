// Compilation: order, culling, lifetimes and aliasing, DOT, and that aliasing changes no pixel.
#include "guidegraph/resource.h"
#include "test_common.h"

namespace guidegraph::test {
namespace {

using ::testing::ElementsAre;
using ::testing::HasSubstr;

class GraphCompile : public GraphTest {};

// c1 -> add1 -> add2 -> add3 (output); c2 feeds add2.b; "unused" feeds nothing.
const char* kChain = R"({
  "passes": {
    "add3":   { "type": "Add" },
    "unused": { "type": "Const" },
    "add2":   { "type": "Add" },
    "c1":     { "type": "Const", "params": { "value": 1.0 } },
    "add1":   { "type": "Add" },
    "c2":     { "type": "Const", "params": { "value": 10.0 } }
  },
  "edges": [
    ["add2.out", "add3.a"], ["c1.out", "add1.a"], ["add1.out", "add2.a"], ["c2.out", "add2.b"]
  ],
  "outputs": ["add3.out"]
})";

TEST_F(GraphCompile, TopologicalOrderAndCulling) {
  auto graph = makeGraph(kChain);
  // Dependencies first; ties in declaration order.
  EXPECT_THAT(graph->executionOrder(), ElementsAre("c1", "add1", "c2", "add2", "add3"));
  EXPECT_THAT(graph->culledPasses(), ElementsAre("unused"));
}

TEST_F(GraphCompile, ComputesTheChain) {
  auto graph = makeGraph(kChain, 8, 4);
  graph->execute();
  std::vector<float> texels = readTexture(device, graph->texture("add3.out"));
  ASSERT_EQ(texels.size(), 8u * 4u * 4u);
  for (float v : texels) ASSERT_FLOAT_EQ(v, 11.0f);  // (1 + 0) + 10, then + 0
}

TEST_F(GraphCompile, TransientsAliasWhenLifetimesDoNotOverlap) {
  auto graph = makeGraph(kChain, 64, 64);
  MemoryReport m = graph->memory();
  // c1.out, add1.out, c2.out, add2.out are transient; c1.out dies when add1 ran, so c2.out
  // can take its memory; add1.out dies at add2, the last of them.
  EXPECT_EQ(m.transientTextures, 4u);
  EXPECT_LT(m.aliasSlots, m.transientTextures);
  EXPECT_LT(m.bytesWithAliasing, m.bytesWithoutAliasing);
  EXPECT_GE(m.bytesWithoutAliasing, 5u * 64 * 64 * 16);  // five rgba32f textures
}

// A transient texture's memory is another's once its last reader ran: the host may neither
// read it after a frame nor write it before one, so texture() refuses it and says what to do;
// without aliasing, or once marked, it is the host's to use.
TEST_F(GraphCompile, TransientTexturesAreNotTheHostsToUse) {
  auto graph = makeGraph(kChain, 8, 8);
  graph->execute();
  try {
    graph->texture("c1.out");
    ADD_FAILURE() << "a transient texture was handed out";
  } catch (const Error& e) {
    EXPECT_THAT(e.what(), HasSubstr("graph texture 'c1.out' is transient (its memory is shared "
                                    "with other textures within a frame): list it in the "
                                    "graph's \"outputs\" to read or write it"));
  }
  GraphOptions options;
  options.width = options.height = 8;
  options.aliasTransients = false;
  Graph plain(device, registry, *shaders, GraphDesc::parse(kChain, "chain.json"), options);
  plain.execute();
  EXPECT_EQ(readTexture(device, plain.texture("c1.out")).size(), 8u * 8u * 4u);
  EXPECT_EQ(readTexture(device, graph->texture("add3.out")).size(), 8u * 8u * 4u);
}

TEST_F(GraphCompile, AliasingChangesNoPixel) {
  GraphOptions options;
  options.width = 32;
  options.height = 32;
  options.aliasTransients = false;
  Graph plain(device, registry, *shaders, GraphDesc::parse(kChain, "chain.json"), options);
  auto aliased = makeGraph(kChain, 32, 32);
  EXPECT_EQ(plain.memory().aliasSlots, 0u);
  EXPECT_EQ(plain.memory().bytesWithAliasing, plain.memory().bytesWithoutAliasing);
  for (int frame = 0; frame < 3; ++frame) {
    plain.execute();
    aliased->execute();
  }
  EXPECT_EQ(readTexture(device, plain.texture("add3.out")),
            readTexture(device, aliased->texture("add3.out")));
}

TEST_F(GraphCompile, DotShowsPassesEdgesHistoryAndCulled) {
  auto graph = makeGraph(
      R"({"passes": {"a": {"type": "Const"}, "b": {"type": "Add"}, "x": {"type": "Const"}},
      "edges": [["a.out", "b.a"]], "history": [["b.out", "b.b"]], "outputs": ["b.out"]})");
  std::string dot = graph->dot();
  EXPECT_THAT(dot, HasSubstr("digraph"));
  EXPECT_THAT(dot, HasSubstr("\"a\" -> \"b\" [label=\"out → a\"]"));
  EXPECT_THAT(dot, HasSubstr("style=dashed"));
  EXPECT_THAT(dot, HasSubstr("\"x\" [label=\"x\\n(Const)\", color=gray"));
}

TEST_F(GraphCompile, TimestampsArePlausible) {
  auto graph = makeGraph(kChain, 64, 64);
  // Passes run back to back, so their sum is the frame up to the barriers between them. On a
  // loaded CPU device the gaps can grow in one frame, so the best of a few frames is judged.
  double bestShare = 0.0;
  for (int frame = 0; frame < 5; ++frame) {
    graph->execute();
    const auto& timings = graph->lastTimings();
    ASSERT_EQ(timings.size(), 5u);
    double sum = 0;
    for (const auto& t : timings) {
      EXPECT_GT(t.ms, 0.0) << t.pass;
      sum += t.ms;
    }
    EXPECT_LE(sum, graph->lastFrameMs() * 1.0001);
    bestShare = std::max(bestShare, sum / graph->lastFrameMs());
  }
  EXPECT_GT(bestShare, 0.5);
}

TEST_F(GraphCompile, StageMarksAreTimedWithTheirPass) {
  auto graph = makeGraph(R"({"passes": {"a": {"type": "Staged", "params": {"stages": 3}},
    "b": {"type": "Staged", "params": {"stages": 1}}}, "outputs": ["a.out", "b.out"]})");
  graph->execute();
  if (device.timestampPeriodNs() == 0) GTEST_SKIP() << "no timestamps";
  const auto& timings = graph->lastTimings();
  ASSERT_EQ(timings.size(), 2u);
  ASSERT_EQ(timings[0].stages.size(), 3u);
  EXPECT_EQ(timings[0].stages[2].name, "s2");
  ASSERT_EQ(timings[1].stages.size(), 1u);
  for (const auto& t : timings) {
    double sum = 0;
    for (const StageTiming& s : t.stages) sum += s.ms;
    EXPECT_LE(sum, t.ms * 1.0001 + 1e-6) << t.pass;
  }
}

TEST_F(GraphCompile, StageMarksBeyondTheFrameBudgetAreDropped) {
  // 50 + 50 marks: the second pass keeps the 14 that fit; no crash, later frames the same.
  auto graph = makeGraph(R"({"passes": {"a": {"type": "Staged", "params": {"stages": 50}},
    "b": {"type": "Staged", "params": {"stages": 50}}}, "outputs": ["a.out", "b.out"]})");
  for (int f = 0; f < 2; ++f) graph->execute();
  if (device.timestampPeriodNs() == 0) GTEST_SKIP() << "no timestamps";
  const auto& timings = graph->lastTimings();
  ASSERT_EQ(timings.size(), 2u);
  EXPECT_EQ(timings[0].stages.size(), 50u);
  EXPECT_EQ(timings[1].stages.size(), kMaxStageMarks - 50u);
}

}  // namespace
}  // namespace guidegraph::test
