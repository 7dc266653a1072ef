// MixtureTrain's window at pass level, 5x5 (the paper's) and 7x7: with one valid VPL in the
// whole image, at each of the 24 or 48 offsets in turn, the centre pixel trains on it (its
// state moves), and with none it does not. An off-by-one in the window walk (the centre read
// twice, a neighbour never) fails.
#include <cstring>
#include <string>

#include "guidegraph/resource.h"
#include "test_common.h"

namespace guidegraph::test {
namespace {

constexpr uint32_t kSize = 8;             // one 8x8 workgroup tile
constexpr int kCentre = 3;                // its window (up to 7x7) lies inside the image
constexpr uint32_t kVplFloats = 12;       // common/vpl.glsl: three vec4
constexpr uint32_t kValidBrdf = 1u | 2u;  // VPL_VALID | VPL_BRDF_SAMPLED

// MixtureTrain's inputs as graph outputs: textures the test writes, and the VPL buffer copied
// each frame from a host buffer the test fills.
class TrainInputs : public RenderPass {
 public:
  static ParamSchema schema() { return {}; }
  void reflect(Reflection& r) const override {
    r.addOutput("posW", "").format(Format::RGBA32F);
    r.addOutput("normW", "").format(Format::RGBA32F);
    r.addOutput("baseColor", "").format(Format::RGBA16F);
    r.addOutput("specRough", "").format(Format::RGBA16F);
    r.addOutput("moments", "").format(Format::RGBA32F);
    r.addOutput("state", "").format(Format::RGBA32F);
    r.addOutputBuffer("vpl", "").bytesPerPixel(kVplFloats * 4);
  }
  void execute(ExecuteContext& ctx) override {
    Buffer& vpl = ctx.buffer("vpl");
    ctx.prepare(vpl, transferDestination());
    VkBufferCopy region{0, 0, std::min(vpl.size, source->size())};
    vkCmdCopyBuffer(ctx.cmd, source->buffer().buffer, vpl.buffer, 1, &region);
  }
  static HostBuffer* source;
};
HostBuffer* TrainInputs::source = nullptr;

const char* kGraph = R"({
  "passes": {
    "in": { "type": "TrainInputs" },
    "train": { "type": "MixtureTrain", "params": { "fixedSamples": 25, "window": WINDOW,
                                                 "preload": "PRELOAD" } }
  },
  "edges": [
    ["in.posW", "train.posW"], ["in.normW", "train.normW"], ["in.baseColor", "train.baseColor"],
    ["in.specRough", "train.specRough"], ["in.moments", "train.moments"],
    ["in.state", "train.state"], ["in.vpl", "train.vpl"]
  ],
  "outputs": ["train.mixtureMoments", "train.mixtureState", "in.posW", "in.normW",
              "in.baseColor", "in.specRough", "in.moments", "in.state"]
})";

float bitsAsFloat(uint32_t bits) {
  float f;
  std::memcpy(&f, &bits, sizeof f);
  return f;
}

class MixtureTrainWindow : public GraphTest {
 protected:
  void SetUp() override {
    GraphTest::SetUp();
    registry.add<TrainInputs>("TrainInputs", "MixtureTrain inputs written by the test");
  }
  void checkEachOffsetIsRead(int window, const std::string& preload);
};

// Both ways of reading the window: preloaded into shared memory and read straight from the
// buffer.
TEST_F(MixtureTrainWindow, EachOffsetOfTheWindowIsReadOnce) {
  for (const char* preload : {"shared", "direct"}) {
    for (int window : {5, 7}) {
      SCOPED_TRACE("window " + std::to_string(window) + ", preload " + preload);
      checkEachOffsetIsRead(window, preload);
    }
  }
}

void MixtureTrainWindow::checkEachOffsetIsRead(int window, const std::string& preload) {
  HostBuffer vpls(device, size_t(kSize) * kSize * kVplFloats * 4, "test.vpl");
  TrainInputs::source = &vpls;
  std::string json = kGraph;
  json.replace(json.find("WINDOW"), 6, std::to_string(window));
  json.replace(json.find("PRELOAD"), 7, preload);
  auto graph = makeGraph(json, kSize, kSize, "train.json");
  // A diffuse plane z = 0 facing +z, every pixel 0.1 apart; the lobe starts untrained.
  const size_t texels = size_t(kSize) * kSize;
  std::vector<float> pos(texels * 4), normal(texels * 4), base(texels * 4), spec(texels * 4),
      moments(texels * 4), state(texels * 4);
  for (uint32_t y = 0; y < kSize; ++y) {
    for (uint32_t x = 0; x < kSize; ++x) {
      size_t i = (size_t(y) * kSize + x) * 4;
      float p[4] = {0.1f * float(x), 0.1f * float(y), 0.0f, 1.0f};
      std::copy_n(p, 4, &pos[i]);
      normal[i + 2] = 1.0f;
      base[i] = base[i + 1] = base[i + 2] = 0.8f;
      spec[i] = 0.5f;
      spec[i + 1] = 1.0f;  // rough: no glossy clamp on pi
      float m[4] = {0.5f, 0.5f, 0.25f + 1.0f / 12.0f, 0.25f + 1.0f / 12.0f};
      std::copy_n(m, 4, &moments[i]);
      float s[4] = {0.25f, 0.1f, 0.0f, 0.0f};
      std::copy_n(s, 4, &state[i]);
    }
  }
  writeTexture(device, graph->texture("in.posW"), pos);
  writeTexture(device, graph->texture("in.normW"), normal);
  writeTexture(device, graph->texture("in.baseColor"), base);
  writeTexture(device, graph->texture("in.specRough"), spec);
  writeTexture(device, graph->texture("in.moments"), moments);
  writeTexture(device, graph->texture("in.state"), state);

  const size_t centre = size_t(kCentre) * kSize + kCentre;
  // The centre's trained moments and state when only the pixel at `offset` has a VPL (none
  // when `offset` is null): a BRDF-sampled hit above and beside the centre.
  auto train = [&](const int* offset) {
    std::vector<float> data(texels * kVplFloats, 0.0f);
    if (offset) {
      int x = kCentre + offset[0], y = kCentre + offset[1];
      float* v = &data[(size_t(y) * kSize + size_t(x)) * kVplFloats];
      float hit[4] = {0.1f * float(kCentre) + 0.3f, 0.1f * float(kCentre) + 0.2f, 1.0f, 0.3f};
      float radiance[4] = {1.0f, 1.0f, 1.0f, bitsAsFloat(kValidBrdf)};
      float hitNormal[4] = {0.0f, 0.0f, -1.0f, 0.3f};
      std::copy_n(hit, 4, v);
      std::copy_n(radiance, 4, v + 4);
      std::copy_n(hitNormal, 4, v + 8);
    }
    vpls.write(std::span<const float>(data));
    graph->execute();
    std::vector<float> m = readTexture(device, graph->texture("train.mixtureMoments"));
    std::vector<float> s = readTexture(device, graph->texture("train.mixtureState"));
    return std::vector<float>{m[centre * 4],     m[centre * 4 + 1], m[centre * 4 + 2],
                              m[centre * 4 + 3], s[centre * 4],     s[centre * 4 + 1],
                              s[centre * 4 + 2], s[centre * 4 + 3]};
  };
  std::vector<float> untrained = train(nullptr);
  EXPECT_EQ(train(nullptr), untrained) << "no VPL, no change: the comparison below means it";
  int own[2] = {0, 0};
  EXPECT_NE(train(own), untrained) << "the pixel's own VPL";
  const int radius = window / 2;
  for (int dy = -radius; dy <= radius; ++dy) {
    for (int dx = -radius; dx <= radius; ++dx) {
      if (dx == 0 && dy == 0) continue;
      int offset[2] = {dx, dy};
      EXPECT_NE(train(offset), untrained)
          << "the VPL at offset (" << dx << ", " << dy << ") did not reach the centre";
    }
  }
  TrainInputs::source = nullptr;
}

}  // namespace
}  // namespace guidegraph::test
