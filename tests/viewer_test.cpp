// The viewer under a display (ctest runs these under xvfb-run; without DISPLAY they skip): it
// opens, renders, and the same functions its panel calls change a parameter, resize, switch
// graphs and outputs; the presented image and the screenshot match a headless render.
#include "viewer.h"

#include <cstdlib>

#include "error_measure_helpers.h"
#include "guidegraph/gpu_scene.h"
#include "guidegraph/image_io.h"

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
};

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
