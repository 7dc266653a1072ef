// Reproject at pass level: a surface whose normal turned by about 20 degrees since the last
// frame keeps its lobe, carried into the new hemisphere frame exactly as guidingChangeFrame
// (checked on its own in guiding_test.cpp) carries it from the old normal to the new one. A
// pass that skips the transform, or applies it with the frames swapped, fails.
#include <algorithm>
#include <cmath>
#include <string>
#include <vector>

#include "guidegraph/resource.h"
#include "harness.h"
#include "test_common.h"

namespace guidegraph::test {
namespace {

constexpr uint32_t kSize = 8;

// Reproject's inputs as graph outputs the test writes.
class ReprojectInputs : public RenderPass {
 public:
  static ParamSchema schema() { return {}; }
  void reflect(Reflection& r) const override {
    r.addOutput("mvec", "").format(Format::RG32F);
    r.addOutput("posW", "").format(Format::RGBA32F);
    r.addOutput("normW", "").format(Format::RGBA32F);
    r.addOutput("specRough", "").format(Format::RGBA16F);
    r.addOutput("prevPosW", "").format(Format::RGBA32F);
    r.addOutput("prevNormW", "").format(Format::RGBA32F);
    r.addOutput("prevMoments", "").format(Format::RGBA32F);
    r.addOutput("prevState", "").format(Format::RGBA32F);
  }
  void execute(ExecuteContext&) override {}
};

const char* kGraph = R"({
  "passes": {
    "in": { "type": "ReprojectInputs" },
    "reproject": { "type": "Reproject" }
  },
  "edges": [
    ["in.mvec", "reproject.mvec"], ["in.posW", "reproject.posW"], ["in.normW", "reproject.normW"],
    ["in.specRough", "reproject.specRough"], ["in.prevPosW", "reproject.prevPosW"],
    ["in.prevNormW", "reproject.prevNormW"], ["in.prevMoments", "reproject.prevMoments"],
    ["in.prevState", "reproject.prevState"]
  ],
  "outputs": ["reproject.moments", "reproject.state", "in.mvec", "in.posW", "in.normW",
              "in.specRough", "in.prevPosW", "in.prevNormW", "in.prevMoments", "in.prevState"]
})";

// tests/shaders/harness/guiding_frame.comp, mode 0.
struct FrameCase {
  float a[4], b[4], c[4], d[4];
};
struct FrameResult {
  float moments[4], extra[4], directions[4], flags[4], empirical[4];
};

class ReprojectPass : public GraphTest {
 protected:
  void SetUp() override {
    GraphTest::SetUp();
    registry.add<ReprojectInputs>("ReprojectInputs", "Reproject inputs written by the test");
  }
  FrameResult changeFrame(const FrameCase& c) {
    ComputeProgram program(device, *shaders, "harness/guiding_frame.comp");
    HostBuffer in(device, sizeof(FrameCase));
    in.write(std::span<const FrameCase>(&c, 1));
    HostBuffer out(device, sizeof(FrameResult));
    program.set("cases", in.buffer());
    program.set("results", out.buffer());
    struct {
      uint32_t count, mode, pad0, pad1;
    } constants{1, 0, 0, 0};
    program.setConstants(constants);
    dispatchAndWait(device, program, 1);
    return out.read<FrameResult>(1)[0];
  }
};

TEST_F(ReprojectPass, TurnedNormalCarriesTheLobeIntoTheNewFrame) {
  auto graph = makeGraph(kGraph, kSize, kSize, "reproject.json");
  const float angle = 20.0f * 3.14159265f / 180.0f;
  const float oldNormal[3] = {0.0f, 0.0f, 1.0f};
  const float newNormal[3] = {0.0f, std::sin(angle), std::cos(angle)};
  // A trained lobe: mean (0.62, 0.41), small covariance, pi 0.4, k 7, mean weight 2.
  const float mx = 0.62f, my = 0.41f, xx = 4e-4f, xy = 1e-4f, yy = 3e-4f;
  const float moments[4] = {mx, my, xx + mx * mx, yy + my * my};
  const float state[4] = {xy + mx * my, 0.4f, 7.0f, 2.0f};

  const size_t texels = size_t(kSize) * kSize;
  std::vector<float> mvec(texels * 2, 0.0f), pos(texels * 4), normal(texels * 4),
      prevNormal(texels * 4), spec(texels * 4), prevMoments(texels * 4), prevState(texels * 4);
  for (uint32_t y = 0; y < kSize; ++y) {
    for (uint32_t x = 0; x < kSize; ++x) {
      size_t i = (size_t(y) * kSize + x) * 4;
      // The same points on a plane that turned about its pixel: no depth change along the
      // new normal, so the history is accepted.
      pos[i] = 0.1f * float(x);
      pos[i + 1] = 0.1f * float(y) * std::cos(angle);
      pos[i + 2] = -0.1f * float(y) * std::sin(angle) + 5.0f;
      pos[i + 3] = 1.0f;
      std::copy_n(newNormal, 3, &normal[i]);
      std::copy_n(oldNormal, 3, &prevNormal[i]);
      spec[i + 1] = 1.0f;  // rough: no view-dependent restart
      std::copy_n(moments, 4, &prevMoments[i]);
      std::copy_n(state, 4, &prevState[i]);
    }
  }
  writeTexture(device, graph->texture("in.mvec"), mvec);
  writeTexture(device, graph->texture("in.posW"), pos);
  writeTexture(device, graph->texture("in.normW"), normal);
  writeTexture(device, graph->texture("in.specRough"), spec);
  writeTexture(device, graph->texture("in.prevPosW"), pos);
  writeTexture(device, graph->texture("in.prevNormW"), prevNormal);
  writeTexture(device, graph->texture("in.prevMoments"), prevMoments);
  writeTexture(device, graph->texture("in.prevState"), prevState);
  graph->execute();
  std::vector<float> outMoments = readTexture(device, graph->texture("reproject.moments"));
  std::vector<float> outState = readTexture(device, graph->texture("reproject.state"));

  FrameCase c{};
  std::copy_n(oldNormal, 3, c.a);
  std::copy_n(newNormal, 3, c.b);
  std::copy_n(moments, 4, c.c);
  std::copy_n(state, 3, c.d);
  FrameResult expected = changeFrame(c);
  ASSERT_EQ(expected.flags[0], 1.0f) << "the harness keeps this lobe";
  EXPECT_GT(expected.directions[0], 1.0f - 1e-5f) << "it stays on its world direction";
  // The transform moves the mean well beyond rounding, so an identity would be seen.
  ASSERT_GT(std::hypot(expected.moments[0] - mx, expected.moments[1] - my), 0.02f);
  for (size_t p = 0; p < texels; ++p) {
    for (int k = 0; k < 4; ++k) {
      EXPECT_NEAR(outMoments[p * 4 + k], expected.moments[k], 2e-5f) << "pixel " << p << " m" << k;
    }
    EXPECT_NEAR(outState[p * 4], expected.extra[0], 2e-5f) << "pixel " << p << " E[XY]";
    EXPECT_FLOAT_EQ(outState[p * 4 + 1], 0.4f) << "pixel " << p << " pi";
    EXPECT_FLOAT_EQ(outState[p * 4 + 2], 7.0f) << "pixel " << p << " k";
    if (testing::Test::HasFailure()) break;
  }
}

// The hard geometric cut: the same surface, unmoved, keeps its history while its material ID
// (normW.w, material index + 1) matches; a texel whose ID changed starts again, however close
// and parallel the surfaces are; ID 0 (a host's G-buffer without IDs) never cuts; and
// materialCut false keeps every texel.
TEST_F(ReprojectPass, AnotherMaterialStartsANewHistory) {
  for (bool cut : {true, false}) {
    SCOPED_TRACE(cut ? "materialCut on" : "materialCut off");
    GraphDesc desc = GraphDesc::parse(kGraph, "reproject.json");
    desc.setParam("reproject", "materialCut", cut);
    GraphOptions options;
    options.width = options.height = kSize;
    Graph graph(device, registry, *shaders, desc, options);
    const float mx = 0.3f, my = 0.7f;
    const float moments[4] = {mx, my, 1e-3f + mx * mx, 1e-3f + my * my};
    const float state[4] = {mx * my, 0.4f, 9.0f, 1.0f};
    const size_t texels = size_t(kSize) * kSize;
    std::vector<float> mvec(texels * 2, 0.0f), pos(texels * 4), normal(texels * 4),
        prevNormal(texels * 4), spec(texels * 4), prevMoments(texels * 4), prevState(texels * 4);
    for (size_t p = 0; p < texels; ++p) {
      size_t i = p * 4;
      pos[i] = 0.1f * float(p % kSize);
      pos[i + 1] = 0.1f * float(p / kSize);
      pos[i + 2] = 5.0f;
      pos[i + 3] = 1.0f;
      normal[i + 2] = prevNormal[i + 2] = 1.0f;
      // Rows 0-1: same material 3; rows 2-3: 3 became 4; rows 4-5: unknown now; 6-7: unknown
      // before.
      uint32_t row = uint32_t(p / kSize);
      normal[i + 3] = row < 2 ? 3.0f : row < 4 ? 4.0f : row < 6 ? 0.0f : 3.0f;
      prevNormal[i + 3] = row < 6 ? 3.0f : 0.0f;
      spec[i + 1] = 1.0f;
      std::copy_n(moments, 4, &prevMoments[i]);
      std::copy_n(state, 4, &prevState[i]);
    }
    writeTexture(device, graph.texture("in.mvec"), mvec);
    writeTexture(device, graph.texture("in.posW"), pos);
    writeTexture(device, graph.texture("in.normW"), normal);
    writeTexture(device, graph.texture("in.specRough"), spec);
    writeTexture(device, graph.texture("in.prevPosW"), pos);
    writeTexture(device, graph.texture("in.prevNormW"), prevNormal);
    writeTexture(device, graph.texture("in.prevMoments"), prevMoments);
    writeTexture(device, graph.texture("in.prevState"), prevState);
    graph.execute();
    std::vector<float> outState = readTexture(device, graph.texture("reproject.state"));
    for (size_t p = 0; p < texels; ++p) {
      uint32_t row = uint32_t(p / kSize);
      bool kept = !cut || row < 2 || row >= 4;
      EXPECT_FLOAT_EQ(outState[p * 4 + 2], kept ? 9.0f : 0.0f) << "pixel " << p << " k";
      if (testing::Test::HasFailure()) break;
    }
  }
}

// Sub-texel motion (issue 31): the motion vector moves this pixel's centre by a known fraction
// of a texel, and the history comes whole from the texel nearest the previous position (lobes
// are never blended). Every previous texel holds a lobe whose k names it (k = index + 1), so
// which texel was read is visible exactly. A half texel sits between two texels: either may
// be taken (GLSL's round() leaves .5 to the implementation), but one whole texel's state. A
// nearest texel outside the image gives way to the nearest of the four inside it; with all
// four outside, the history starts again.
TEST_F(ReprojectPass, SubTexelMotionTakesTheNearestPreviousTexelWhole) {
  GraphDesc desc = GraphDesc::parse(kGraph, "reproject.json");
  GraphOptions options;
  options.width = options.height = kSize;
  Graph graph(device, registry, *shaders, desc, options);
  const size_t texels = size_t(kSize) * kSize;
  const float mx = 0.3f, my = 0.7f;
  std::vector<float> pos(texels * 4), normal(texels * 4), spec(texels * 4), prevMoments(texels * 4),
      prevState(texels * 4);
  for (size_t p = 0; p < texels; ++p) {
    size_t i = p * 4;
    // One unmoved plane facing +z: every texel passes the depth and normal tests.
    pos[i] = 0.1f * float(p % kSize);
    pos[i + 1] = 0.1f * float(p / kSize);
    pos[i + 2] = 5.0f;
    pos[i + 3] = 1.0f;
    normal[i + 2] = 1.0f;
    spec[i + 1] = 1.0f;
    const float moments[4] = {mx, my, 1e-3f + mx * mx, 1e-3f + my * my};
    const float state[4] = {mx * my, 0.4f, float(p + 1), 1.0f};
    std::copy_n(moments, 4, &prevMoments[i]);
    std::copy_n(state, 4, &prevState[i]);
  }
  writeTexture(device, graph.texture("in.posW"), pos);
  writeTexture(device, graph.texture("in.normW"), normal);
  writeTexture(device, graph.texture("in.specRough"), spec);
  writeTexture(device, graph.texture("in.prevPosW"), pos);
  writeTexture(device, graph.texture("in.prevNormW"), normal);
  writeTexture(device, graph.texture("in.prevMoments"), prevMoments);
  writeTexture(device, graph.texture("in.prevState"), prevState);

  struct Motion {
    float dx, dy;  // texels
    int ex, ey;    // the texel offset taken; for a half texel, the alternative below
    int ax, ay;
  };
  // Motion vectors are in UV units: a texel is 1 / kSize, exact in binary for these values.
  const Motion motions[] = {
      {0.0f, 0.0f, 0, 0, 0, 0},      {0.25f, 0.0f, 0, 0, 0, 0},  {-0.25f, 0.0f, 0, 0, 0, 0},
      {0.0f, 0.25f, 0, 0, 0, 0},     {0.75f, 0.0f, 1, 0, 1, 0},  {-0.75f, 0.0f, -1, 0, -1, 0},
      {0.25f, -0.75f, 0, -1, 0, -1}, {1.25f, 0.0f, 1, 0, 1, 0},  {-1.75f, 2.25f, -2, 2, -2, 2},
      {0.5f, 0.0f, 0, 0, 1, 0},      {0.0f, -0.5f, 0, 0, 0, -1},
  };
  for (const Motion& m : motions) {
    SCOPED_TRACE("motion (" + std::to_string(m.dx) + ", " + std::to_string(m.dy) + ") texels");
    std::vector<float> mvec(texels * 2);
    for (size_t p = 0; p < texels; ++p) {
      mvec[p * 2] = m.dx / float(kSize);
      mvec[p * 2 + 1] = m.dy / float(kSize);
    }
    writeTexture(device, graph.texture("in.mvec"), mvec);
    graph.execute();
    std::vector<float> outMoments = readTexture(device, graph.texture("reproject.moments"));
    std::vector<float> outState = readTexture(device, graph.texture("reproject.state"));
    for (int y = 0; y < int(kSize); ++y) {
      for (int x = 0; x < int(kSize); ++x) {
        size_t p = size_t(y) * kSize + size_t(x);
        int taken = int(outState[p * 4 + 2]) - 1;  // -1: a new history (k = 0)
        // Of the four texels around the previous position, the nearest inside the image; at
        // an equal distance either of the tied ones.
        float px = float(x) + m.dx, py = float(y) + m.dy;
        int bx = int(std::floor(px)), by = int(std::floor(py));
        float best = 1e9f;
        std::vector<int> nearest;
        for (int oy = 0; oy < 2; ++oy) {
          for (int ox = 0; ox < 2; ++ox) {
            int tx = bx + ox, ty = by + oy;
            if (tx < 0 || ty < 0 || tx >= int(kSize) || ty >= int(kSize)) continue;
            float d = std::hypot(float(tx) - px, float(ty) - py);
            if (d < best - 1e-6f) best = d, nearest.clear();
            if (d < best + 1e-6f) nearest.push_back(ty * int(kSize) + tx);
          }
        }
        if (nearest.empty()) {
          EXPECT_EQ(taken, -1) << "pixel " << x << "," << y << ": moved in from outside";
          continue;
        }
        EXPECT_NE(std::find(nearest.begin(), nearest.end(), taken), nearest.end())
            << "pixel " << x << "," << y << " took texel " << taken;
        // Well inside, the table's texel itself (or its alternative at a half texel).
        if (x >= 2 && x < 6 && y >= 2 && y < 6) {
          int expected = (y + m.ey) * int(kSize) + x + m.ex;
          int alternative = (y + m.ay) * int(kSize) + x + m.ax;
          EXPECT_TRUE(taken == expected || taken == alternative)
              << "pixel " << x << "," << y << " took texel " << taken << ", expected " << expected;
        }
        // Whole: the taken texel's moments and weight, bit for bit (same normal: no transform).
        EXPECT_EQ(outMoments[p * 4], mx) << "pixel " << x << "," << y;
        EXPECT_EQ(outMoments[p * 4 + 1], my) << "pixel " << x << "," << y;
        EXPECT_EQ(outState[p * 4 + 1], 0.4f) << "pixel " << x << "," << y;
        if (testing::Test::HasFailure()) return;
      }
    }
  }
}

}  // namespace
}  // namespace guidegraph::test
