// History edges: double-buffered, cleared and flagged invalid on the first frame and on reset.
#include "guidegraph/resource.h"
#include "test_common.h"

namespace guidegraph::test {
namespace {

class History : public GraphTest {};

const char* kCounter = R"({
  "passes": { "counter": { "type": "Counter" } },
  "history": [ ["counter.count", "counter.previous"] ],
  "outputs": ["counter.count"]
})";

float valueAt(Device& device, Texture& texture) {
  return readTexture(device, texture)[0];
}

TEST_F(History, CountsFramesAndStartsInvalid) {
  auto graph = makeGraph(kCounter, 4, 4);
  for (int frame = 1; frame <= 5; ++frame) {
    graph->execute();
    EXPECT_FLOAT_EQ(valueAt(device, graph->texture("counter.count")), float(frame)) << frame;
  }
}

TEST_F(History, ResetStartsOver) {
  auto graph = makeGraph(kCounter, 4, 4);
  for (int i = 0; i < 3; ++i) graph->execute();
  graph->reset();
  graph->execute();
  EXPECT_FLOAT_EQ(valueAt(device, graph->texture("counter.count")), 1.0f);
  graph->execute();
  EXPECT_FLOAT_EQ(valueAt(device, graph->texture("counter.count")), 2.0f);
}

TEST_F(History, PassIsToldWhenHistoryIsInvalid) {
  struct Probe : RenderPass {
    static ParamSchema schema() { return {}; }
    void reflect(Reflection& r) const override {
      r.addInput("previous", "").format(Format::RGBA32F);
      r.addOutput("out", "").format(Format::RGBA32F);
    }
    void execute(ExecuteContext& ctx) override {
      seen.push_back(ctx.historyValid("previous"));
      resets.push_back(ctx.resetRequested());
    }
    std::vector<bool> seen, resets;
  };
  static Probe* probe = nullptr;
  registry.addFactory("Probe", "", {}, [] {
    auto p = std::make_unique<Probe>();
    probe = p.get();
    return p;
  });
  auto graph = makeGraph(
      R"({"passes": {"p": {"type": "Probe"}}, "history": [["p.out", "p.previous"]], "outputs": ["p.out"]})");
  graph->execute();
  graph->execute();
  graph->reset();
  graph->execute();
  EXPECT_EQ(probe->seen, (std::vector<bool>{false, true, false}));
  EXPECT_EQ(probe->resets, (std::vector<bool>{true, false, true}));
}

TEST_F(History, HistoryProducerIsKeptAliveAndReadsClearedFirstFrame) {
  // b reads last frame's c.out; c is only reachable through that history edge.
  auto graph = makeGraph(
      R"({"passes": {"a": {"type": "Const", "params": {"value": 3.0}}, "b": {"type": "Add"}, "c": {"type": "Add"}},
      "edges": [["a.out", "b.a"], ["a.out", "c.a"]], "history": [["c.out", "b.b"]], "outputs": ["b.out"]})",
      4, 4);
  EXPECT_TRUE(graph->culledPasses().empty());
  graph->execute();
  EXPECT_FLOAT_EQ(valueAt(device, graph->texture("b.out")), 3.0f);  // 3 + cleared 0
  graph->execute();
  EXPECT_FLOAT_EQ(valueAt(device, graph->texture("b.out")), 6.0f);  // 3 + last frame's 3
}

// Buffers read through a history edge are double-buffered too, and start as zeros.
TEST_F(History, BufferHistoryCountsFramesAndResets) {
  auto graph = makeGraph(R"({"passes": {"c": {"type": "BufferCounter"}},
      "history": [["c.count", "c.previous"]], "outputs": ["c.count"]})",
                         4, 4);
  auto countAt = [&](size_t word) {
    Buffer& b = graph->buffer("c.count");
    return readBuffer<uint32_t>(device, b)[word];
  };
  for (uint32_t frame = 1; frame <= 3; ++frame) {
    graph->execute();
    EXPECT_EQ(countAt(0), frame);
    EXPECT_EQ(countAt(99), frame);
  }
  graph->reset();
  graph->execute();
  EXPECT_EQ(countAt(7), 1u);
}

}  // namespace
}  // namespace guidegraph::test
