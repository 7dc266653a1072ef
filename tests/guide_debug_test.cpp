// GuideDebug (the guide's debug views and the inspector's probe), run headless through
// graphs/pg_debug.json: its views agree with Γ pixel by pixel, and the probe's densities are
// those the trace samples with, in both of its parameterisations.
#include <cmath>
#include <numbers>

#include "GuideDebug/guide_probe.h"
#include "guidegraph/gpu_scene.h"
#include "guidegraph/resource.h"
#include "test_common.h"

namespace guidegraph::test {
namespace {

constexpr uint32_t kWidth = 48, kHeight = 32;

class GuideDebugPass : public GraphTest {
 protected:
  std::unique_ptr<Graph> debugGraph(GpuScene& scene, int probeX, int probeY) {
    GraphDesc desc = GraphDesc::load(sourceDir() / "graphs" / "pg_debug.json");
    desc.setParam("debug", "probeX", probeX);
    desc.setParam("debug", "probeY", probeY);
    GraphOptions options;
    options.width = kWidth;
    options.height = kHeight;
    options.scene = &scene;
    return std::make_unique<Graph>(device, registry, *shaders, desc, options);
  }
  GuideProbe probeOf(Graph& graph) {
    return GuideProbe::parse(readBuffer<float>(device, graph.buffer("debug.probe")));
  }
};

TEST_F(GuideDebugPass, ViewsFollowTheTrainedState) {
  GpuScene scene(device, providedScene("cornell-box"));
  auto graph = debugGraph(scene, kWidth / 2, kHeight / 2);
  for (int f = 0; f < 6; ++f) graph->execute();
  std::vector<float> state = readTexture(device, graph->texture("train.mixtureState"));
  std::vector<float> position = readTexture(device, graph->texture("gbuffer.posW"));
  std::vector<float> weight = readTexture(device, graph->texture("debug.weight"));
  std::vector<float> epochs = readTexture(device, graph->texture("debug.epochs"));
  std::vector<float> radiance = readTexture(device, graph->texture("debug.vplRadiance"));
  int trained = 0, background = 0;
  for (uint32_t i = 0; i < kWidth * kHeight; ++i) {
    for (int c = 0; c < 4; ++c) ASSERT_TRUE(std::isfinite(radiance[4 * i + c])) << i;
    bool surface = position[4 * i + 3] != 0.0f;
    float k = state[4 * i + 2];
    if (!surface) {
      ++background;
      EXPECT_EQ(weight[4 * i] + weight[4 * i + 1] + weight[4 * i + 2], 0.0f) << i;
      continue;
    }
    if (k < 1.0f) {  // untrained: the grey of "BRDF only"
      EXPECT_NEAR(weight[4 * i], 0.25f, 0.01f) << i;
      continue;
    }
    ++trained;
    // Epochs: the ramp's end is yellow at k >= kMax; its blue channel falls as k rises.
    if (k >= 10.0f) {
      EXPECT_GT(epochs[4 * i], 0.9f) << i;
    }
  }
  EXPECT_GT(trained, int(kWidth * kHeight - background) / 2) << "the guide trained too few pixels";
  EXPECT_GT(background, 0) << "the Cornell box's open front shows the black sky";
  for (const auto& m : device.validationMessages()) ADD_FAILURE() << m.text;
}

TEST_F(GuideDebugPass, ProbeHoldsThePixelsLobeAndConsistentDensities) {
  GpuScene scene(device, providedScene("cornell-box"));
  const int px = kWidth / 2, py = kHeight / 3;
  auto graph = debugGraph(scene, px, py);
  for (int f = 0; f < 8; ++f) graph->execute();
  GuideProbe probe = probeOf(*graph);
  ASSERT_TRUE(probe.valid);
  EXPECT_EQ(probe.pixelX, px);
  EXPECT_EQ(probe.pixelY, py);
  EXPECT_EQ(probe.lobeCount, 1u);

  // The lobe is Γ at that pixel, after this frame's training.
  std::vector<float> moments = readTexture(device, graph->texture("train.mixtureMoments"));
  std::vector<float> state = readTexture(device, graph->texture("train.mixtureState"));
  size_t i = 4 * (size_t(py) * kWidth + px);
  const GuideProbe::Lobe& lobe = probe.lobes[0];
  EXPECT_FLOAT_EQ(lobe.weight, std::clamp(state[i + 1], 0.0f, 1.0f));
  EXPECT_FLOAT_EQ(lobe.epochs, state[i + 2]);
  EXPECT_NEAR(lobe.meanX, std::clamp(moments[i], 0.0f, 1.0f), 1e-6f);
  EXPECT_NEAR(lobe.meanY, std::clamp(moments[i + 1], 0.0f, 1.0f), 1e-6f);
  EXPECT_TRUE(lobe.finite);
  EXPECT_GT(lobe.covXX * lobe.covYY - lobe.covXY * lobe.covXY, 0.0f);

  // Each cell: the mixture is the lobes' share plus (1 - pi) of the BRDF's pdf.
  double lobeMass = 0.0, brdfMass = 0.0, mixtureMass = 0.0;
  const double cellArea = 1.0 / double(GuideProbe::kGrid * GuideProbe::kGrid);
  for (const auto& d : probe.square) {
    ASSERT_TRUE(std::isfinite(d.lobes) && std::isfinite(d.brdf) && std::isfinite(d.mixture));
    EXPECT_NEAR(d.mixture, d.lobes + (1.0f - lobe.weight) * d.brdf, 1e-4f * (1.0f + d.mixture));
    lobeMass += d.lobes * cellArea;
    brdfMass += d.brdf * cellArea;
    mixtureMass += d.mixture * cellArea;
  }
  // Densities over the square integrate to (at most) one; the BRDF's cosine lobe on a diffuse
  // wall nearly all of it, a lobe at most its weight.
  EXPECT_NEAR(brdfMass, 1.0, 0.06);
  EXPECT_LE(lobeMass, lobe.weight * 1.02);
  EXPECT_NEAR(mixtureMass, lobeMass + (1.0 - lobe.weight) * brdfMass, 1e-3);

  // The top view of the hemisphere, in solid angle, integrates to the same masses:
  // d(omega) = dx dy / cos(theta) there.
  double diskLobe = 0.0, diskBrdf = 0.0;
  const int n = int(GuideProbe::kGrid);
  const double diskCell = 4.0 / double(n * n);
  for (int row = 0; row < n; ++row) {
    for (int col = 0; col < n; ++col) {
      const GuideProbe::Density& d = probe.disk[size_t(row * n + col)];
      double x = (col + 0.5) * 2.0 / n - 1.0, y = (row + 0.5) * 2.0 / n - 1.0;
      double r2 = x * x + y * y;
      if (r2 >= 1.0) {
        EXPECT_EQ(d.mixture, -1.0f);
        continue;
      }
      double cosTheta = std::sqrt(1.0 - r2);
      diskLobe += d.lobes * diskCell / cosTheta;
      diskBrdf += d.brdf * diskCell / cosTheta;
    }
  }
  EXPECT_NEAR(diskBrdf, brdfMass, 0.05);
  EXPECT_NEAR(diskLobe, lobeMass, 0.05 * std::max(lobeMass, 0.1));

  // The window's VPLs: the centre one is the pixel's own, above its hemisphere with the pdf
  // it was sampled with; every direction is a unit vector in the pixel's frame.
  int inSquare = 0;
  for (const auto& v : probe.vpls) {
    if (!v.inSquare()) continue;
    ++inSquare;
    EXPECT_GE(v.squareX, 0.0f);
    EXPECT_LE(v.squareX, 1.0f);
    EXPECT_NEAR(std::hypot(v.direction[0], v.direction[1], v.direction[2]), 1.0, 1e-4);
    EXPECT_GT(v.direction[2], 0.0f);
    EXPECT_TRUE(std::isfinite(v.trainingWeight) && v.trainingWeight >= 0.0f);
  }
  EXPECT_GT(inSquare, 12) << "most of a wall's window VPLs lie above its hemisphere";
  for (const auto& m : device.validationMessages()) ADD_FAILURE() << m.text;
}

TEST_F(GuideDebugPass, ProbeOutsideTheImageOrOnTheSkyIsEmpty) {
  GpuScene scene(device, providedScene("cornell-box"));
  auto graph = debugGraph(scene, -1, -1);
  graph->execute();
  GuideProbe probe = probeOf(*graph);
  EXPECT_FALSE(probe.valid);
  for (const auto& d : probe.square) EXPECT_EQ(d.mixture, 0.0f);
  graph->setParam("debug", "probeX", int(kWidth) + 5);
  graph->setParam("debug", "probeY", 3);
  graph->execute();
  EXPECT_FALSE(probeOf(*graph).valid);
  for (const auto& m : device.validationMessages()) ADD_FAILURE() << m.text;
}

}  // namespace
}  // namespace guidegraph::test
