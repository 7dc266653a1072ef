// The viewer under a display (ctest runs these under xvfb-run; without DISPLAY they skip): it
// opens, renders, and the same functions its panel calls change a parameter, resize, switch
// graphs and outputs; the presented image and the screenshot match a headless render.
#include "viewer.h"

#include <sys/wait.h>

#include <cstdio>
#include <cstdlib>

#include "error_measure_helpers.h"
#include "guidegraph/gpu_scene.h"
#include "guidegraph/image_io.h"
#include "guidegraph/resource.h"

namespace guidegraph::test {
namespace {

class ViewerTest : public ErrorMeasureTest {
 protected:
  void SetUp() override {
    if (!std::getenv("DISPLAY")) GTEST_SKIP() << "no DISPLAY (ctest runs this under xvfb-run)";
    ErrorMeasureTest::SetUp();
  }
  viewer::ViewerOptions options(const std::string& graph) {
    viewer::ViewerOptions o;
    o.scene = sourceDir() / "samples" / "scenes" / "cornell-box.scene.json";
    o.graph = sourceDir() / "graphs" / graph;
    o.width = 160;
    o.height = 120;
    o.validation = true;
    return o;
  }
  // The same graph, parameters, size and frame count rendered headless with execute().
  void renderHeadless(const std::filesystem::path& graph, uint32_t w, uint32_t h, int frames,
                      const std::filesystem::path& png) {
    auto scene = std::make_shared<Scene>(
        loadScene(sourceDir() / "samples" / "scenes" / "cornell-box.scene.json"));
    GpuScene gpuScene(device, scene);
    GraphDesc desc = GraphDesc::load(graph);
    desc.setParam("tonemap", "exposure", 1.0);
    GraphOptions go;
    go.width = w;
    go.height = h;
    go.scene = &gpuScene;
    Graph headless(device, registry, *shaders, desc, go);
    for (int i = 0; i < frames; ++i) headless.execute();
    saveTexture(device, headless.texture("tonemap.output"), png);
  }
  // The mean absolute difference between a presented region (RGBA floats, `width` wide) and
  // a graph's rgba8 texture scaled to it by nearest neighbour, over the columns [x0, x1).
  double regionDifference(Device& viewerDevice, const std::vector<float>& presented, uint32_t width,
                          uint32_t height, Texture& shown, uint32_t x0, uint32_t x1) {
    std::vector<float> texels = readTexture(viewerDevice, shown);
    double sum = 0.0;
    size_t count = 0;
    for (uint32_t y = 0; y < height; ++y) {
      for (uint32_t x = x0; x < x1; ++x) {
        uint32_t sx = std::min(shown.width - 1, uint32_t(x * uint64_t(shown.width) / width));
        uint32_t sy = std::min(shown.height - 1, uint32_t(y * uint64_t(shown.height) / height));
        for (int c = 0; c < 3; ++c) {
          sum += std::abs(presented[4 * (size_t(y) * width + x) + c] -
                          texels[4 * (size_t(sy) * shown.width + sx) + c]);
          ++count;
        }
      }
    }
    return count ? sum / double(count) : 0.0;
  }
};

TEST_F(ViewerTest, RenderScaleRendersSmallerAndFillsTheWindow) {
  viewer::Viewer v(options("pt.json"));
  v.setRenderScale(0.5f);
  EXPECT_EQ(v.graph().width(), 80u);
  EXPECT_EQ(v.graph().height(), 60u);
  for (int i = 0; i < 2; ++i) ASSERT_TRUE(v.frame());
  std::vector<float> presented = v.capturePresented();
  ASSERT_EQ(presented.size(), size_t(160) * 120 * 4);
  // Each graph pixel covers 2x2 window pixels, unfiltered.
  EXPECT_LT(regionDifference(v.device(), presented, 160, 120, v.graph().texture("tonemap.output"),
                             0, 160),
            0.01);
  size_t mismatched = 0;
  for (uint32_t y = 0; y < 120; y += 2)
    for (uint32_t x = 0; x < 160; x += 2)
      for (int c = 0; c < 3; ++c)
        mismatched += presented[4 * (size_t(y) * 160 + x) + c] !=
                      presented[4 * (size_t(y + 1) * 160 + x + 1) + c];
  EXPECT_EQ(mismatched, 0u);
  v.setRenderScale(0.05f);  // clamped
  EXPECT_FLOAT_EQ(v.renderScale(), viewer::Viewer::kMinRenderScale);
  EXPECT_EQ(v.graph().width(), 40u);
  // A window resize keeps the scale.
  v.setRenderScale(0.5f);
  v.requestWindowSize(200, 100);
  for (int i = 0; i < 50 && v.width() != 200; ++i) ASSERT_TRUE(v.frame());
  ASSERT_EQ(v.width(), 200u);
  EXPECT_EQ(v.graph().width(), 100u);
  EXPECT_EQ(v.graph().height(), 50u);
  auto [px, py] = v.graphPixelAt(101.0, 49.0);
  EXPECT_EQ(px, 50);
  EXPECT_EQ(py, 24);
  for (const auto& m : v.device().validationMessages()) ADD_FAILURE() << m.text;
}

// Issue 31: the viewer in split view used to write its screenshot and then abort at exit
// (SIGABRT, status 134): ~Viewer destroyed the VkDevice before the split graph, whose
// destructor then waited on the destroyed device. Run as a process, as docs/viewer.md shows
// it, it must exit 0 with nothing from the validation layers.
TEST_F(ViewerTest, SplitViewExitsCleanlyAsAProcess) {
  auto dir = tempDir("viewer-split-exit");
  std::filesystem::path cli = GUIDEGRAPH_TEST_CLI;
  std::string command = cli.string() + " view --scene " +
                        (sourceDir() / "samples/scenes/cornell-indirect.scene.json").string() +
                        " --graph " + (sourceDir() / "graphs/pt.json").string() + " --split " +
                        (sourceDir() / "graphs/pg_debug.json").string() +
                        " --scale 0.5 --width 64 --height 36 --frames 2 --validate --screenshot " +
                        (dir / "shot").string() + " 2>&1";
  FILE* pipe = popen(command.c_str(), "r");
  ASSERT_NE(pipe, nullptr);
  std::string output;
  char buffer[4096];
  size_t n;
  while ((n = fread(buffer, 1, sizeof buffer, pipe)) > 0) output.append(buffer, n);
  int status = pclose(pipe);
  ASSERT_TRUE(WIFEXITED(status)) << "killed by a signal: " << output;
  EXPECT_EQ(WEXITSTATUS(status), 0) << output;
  EXPECT_TRUE(std::filesystem::exists(dir / "shot.png"));
}

TEST_F(ViewerTest, SplitViewShowsEachGraphOnItsSideOfTheDivider) {
  viewer::Viewer v(options("pt.json"));
  v.setSplit(sourceDir() / "graphs" / "pg.json");
  ASSERT_NE(v.splitGraph(), nullptr);
  EXPECT_EQ(v.splitOutput(), "tonemap.output");
  v.setSplitPosition(0.25f);
  for (int i = 0; i < 3; ++i) ASSERT_TRUE(v.frame());
  std::vector<float> presented = v.capturePresented();
  Texture& left = v.graph().texture("tonemap.output");
  Texture& right = v.splitGraph()->texture("tonemap.output");
  EXPECT_EQ(v.graph().frameIndex(), v.splitGraph()->frameIndex());
  EXPECT_LT(regionDifference(v.device(), presented, 160, 120, left, 0, 40), 0.01);
  EXPECT_LT(regionDifference(v.device(), presented, 160, 120, right, 40, 160), 0.01);
  // The two graphs' noise differs, so the comparison could tell the sides apart.
  EXPECT_GT(regionDifference(v.device(), presented, 160, 120, left, 40, 160), 0.01);

  // The divider at the left edge shows the split graph alone; its output can change.
  v.setSplitPosition(-1.0f);
  EXPECT_FLOAT_EQ(v.splitPosition(), 0.0f);
  v.selectSplitOutput("trace.color");
  EXPECT_THROW(v.selectSplitOutput("trace.vpl"), Error);
  ASSERT_TRUE(v.frame());
  v.clearSplit();
  EXPECT_EQ(v.splitGraph(), nullptr);
  ASSERT_TRUE(v.frame());
  for (const auto& m : v.device().validationMessages()) ADD_FAILURE() << m.text;
}

TEST_F(ViewerTest, InspectorShowsTheGuideAtAPixel) {
  viewer::Viewer v(options("pt.json"));
  EXPECT_EQ(v.guideDebugPass(), "");
  EXPECT_THAT([&] { v.inspectPixel(10, 10); },
              ::testing::ThrowsMessage<Error>(::testing::HasSubstr("has no GuideDebug pass")));
  v.switchGraph(sourceDir() / "graphs" / "pg_debug.json");
  EXPECT_EQ(v.guideDebugPass(), "debug");
  for (const char* view :
       {"debug.weight", "debug.epochs", "debug.meanDirection", "debug.spread", "debug.vplRadiance"})
    EXPECT_NO_THROW(v.selectOutput(view)) << view;
  EXPECT_THROW(v.inspectPixel(160, 0), Error);
  for (int i = 0; i < 4; ++i) ASSERT_TRUE(v.frame());
  v.inspectPixel(80, 40);
  ASSERT_TRUE(v.frame());
  ASSERT_TRUE(v.inspection().has_value());
  const GuideProbe& probe = *v.inspection();
  EXPECT_EQ(probe.pixelX, 80);
  EXPECT_EQ(probe.pixelY, 40);
  ASSERT_TRUE(probe.valid);
  EXPECT_GE(probe.lobes[0].epochs, 1.0f) << "five frames of training";
  // The probe's lobe is Γ as trained in the frame just shown.
  std::vector<float> state = readTexture(v.device(), v.graph().texture("train.mixtureState"));
  EXPECT_FLOAT_EQ(probe.lobes[0].epochs, state[4 * (40 * 160 + 80) + 2]);
  // Moving the probe does not restart training.
  uint64_t frames = v.graph().frameIndex();
  v.inspectPixel(20, 100);
  ASSERT_TRUE(v.frame());
  EXPECT_EQ(v.graph().frameIndex(), frames + 1);
  EXPECT_EQ(v.inspection()->pixelY, 100);
  // The panel with the inspector's window draws without error.
  v.setUiVisible(true);
  ASSERT_TRUE(v.frame());
  v.stopInspecting();
  EXPECT_FALSE(v.inspection().has_value());
  ASSERT_TRUE(v.frame());
  for (const auto& m : v.device().validationMessages()) ADD_FAILURE() << m.text;
}

TEST_F(ViewerTest, RendersAndItsUiActionsMatchTheHeadlessRender) {
  auto dir = tempDir("viewer");
  viewer::Viewer v(options("pt.json"));
  EXPECT_EQ(v.displayedOutput(), "tonemap.output");
  for (int i = 0; i < 3; ++i) ASSERT_TRUE(v.frame());
  EXPECT_EQ(v.framesPresented(), 3u);
  EXPECT_GT(v.cpuFrameMs(), 0.0);

  // A parameter change, as the panel's slider makes it.
  v.setParam("tonemap", "exposure", 1.0);
  EXPECT_FLOAT_EQ(v.graph().pass("tonemap").params().getFloat("exposure"), 1.0f);
  EXPECT_THROW(v.setParam("tonemap", "exposure", 100.0), Error);
  ASSERT_TRUE(v.frame());

  // A resize, through the window system and the framebuffer-size callback.
  v.requestWindowSize(200, 100);
  for (int i = 0; i < 50 && v.width() != 200; ++i) ASSERT_TRUE(v.frame());
  ASSERT_EQ(v.width(), 200u);
  EXPECT_EQ(v.height(), 100u);
  EXPECT_EQ(v.graph().width(), 200u);
  EXPECT_EQ(v.graph().texture("tonemap.output").height, 100u);

  // Reset, render 4 frames, then capture what the 5th frame presents.
  v.resetAccumulation();
  for (int i = 0; i < 4; ++i) ASSERT_TRUE(v.frame());
  std::vector<float> presented = v.capturePresented();
  EXPECT_EQ(v.graph().frameIndex(), 5u);
  v.screenshot(dir / "shot");
  ASSERT_TRUE(std::filesystem::exists(dir / "shot.exr"));
  saveImage(dir / "presented.png", Image{200, 100, 4, presented});

  Image shot = loadImage(dir / "shot.png");
  double mean = 0.0;
  for (float x : shot.pixels) mean += x;
  mean /= double(shot.pixels.size());
  EXPECT_GT(mean, 0.05) << "the screenshot is black";

  renderHeadless(sourceDir() / "graphs" / "pt.json", 200, 100, 5, dir / "headless.png");
  ErrorMetrics headless = measureFiles(dir / "headless.png", dir / "shot.png", 200, 100);
  EXPECT_LT(headless.flip, 0.01) << "screenshot against the headless render";
  ErrorMetrics window = measureFiles(dir / "shot.png", dir / "presented.png", 200, 100);
  EXPECT_LT(window.flip, 0.01) << "presented image against the screenshot";
  for (const auto& m : v.device().validationMessages()) ADD_FAILURE() << m.text;
}

TEST_F(ViewerTest, SwitchesGraphsOutputsAndCameras) {
  viewer::Viewer v(options("pt.json"));
  ASSERT_TRUE(v.frame());
  bool hasPg = std::filesystem::exists(sourceDir() / "graphs" / "pg.json");
  EXPECT_EQ(v.availableGraphs().size() > 1, hasPg);
  v.selectOutput("trace.color");
  ASSERT_TRUE(v.frame());
  EXPECT_THAT([&] { v.selectOutput("trace.vpl"); },
              ::testing::ThrowsMessage<Error>(::testing::HasSubstr("cannot display 'trace.vpl'")));
  if (hasPg) {
    v.switchGraph(sourceDir() / "graphs" / "pg.json");
    EXPECT_EQ(v.graphFile().filename(), "pg.json");
    EXPECT_EQ(v.displayedOutput(), "trace.color");  // kept: pg marks it too
    for (int i = 0; i < 2; ++i) ASSERT_TRUE(v.frame());
    EXPECT_EQ(v.graph().frameIndex(), 2u);
  }
  v.setCameraMode(viewer::CameraMode::Orbit);
  ASSERT_TRUE(v.frame());
  v.setCameraMode(viewer::CameraMode::Fly);
  v.setCameraSpeed(2.0f);
  ASSERT_TRUE(v.frame());
  for (const auto& m : v.device().validationMessages()) ADD_FAILURE() << m.text;
}

}  // namespace
}  // namespace guidegraph::test
