// The world-space guide (WorldGuide + GuidedPathTrace's worldGuiding): its cells fed crafted
// samples (empty and dark cells, one huge sample, non-finite input, more keys than slots),
// and the shipped graphs/pg_world.json trained on a scene (cells in use, finite, in range).
#include "common/world_guide.h"

#include <cmath>
#include <cstring>
#include <fstream>
#include <glm/glm.hpp>
#include <glm/gtc/packing.hpp>

#include "guidegraph/gpu_scene.h"
#include "guidegraph/resource.h"
#include "guidegraph/scene.h"
#include "test_common.h"

namespace guidegraph::test {
namespace {

// common/world_guide.glsl, mirrored.
struct Header {
  uint32_t capacity, side, probes, frame;
  float cellSize, inverseCellSize, unused0, unused1;
  uint32_t inUse, noSlot, overBatch, binned;
  uint32_t reserved[4];
};
struct Cell {
  uint32_t key, age, count, unused;
  float moments[4];
  float extra[4];  // E[XY], pi, k, mean weight
};
struct Sample {
  float position[3];
  float normal;  // octahedral, packSnorm2x16
  float direction, weight, brdfPdf, sourcePdf;
};
// The passes size their buffers from the same constants (common/world_guide.h).
static_assert(sizeof(Header) == kWorldHeaderBytes && sizeof(Cell) == kWorldCellBytes &&
              sizeof(Sample) == kWorldSampleBytes);

float packOctahedral(glm::vec3 n) {
  n /= std::abs(n.x) + std::abs(n.y) + std::abs(n.z);
  glm::vec2 p(n.x, n.y);
  if (n.z < 0.0f) {
    p = (1.0f - glm::abs(glm::vec2(n.y, n.x))) *
        glm::vec2(n.x >= 0.0f ? 1.0f : -1.0f, n.y >= 0.0f ? 1.0f : -1.0f);
  }
  uint32_t bits = glm::packSnorm2x16(p);
  float f;
  std::memcpy(&f, &bits, 4);
  return f;
}

Sample sampleAt(glm::vec3 p, glm::vec3 normal, glm::vec3 direction, float weight,
                float pdf = 0.5f) {
  return {{p.x, p.y, p.z},
          packOctahedral(normal),
          packOctahedral(glm::normalize(direction)),
          weight,
          0.3f,
          pdf};
}

class WorldGuideCells : public GraphTest {};

// The cells of a capacity-64 grid, fed per frame: a cell of only black samples, a cell with
// one sample 1e30 times the others (and more samples than a batch keeps), non-finite and
// below-hemisphere samples, and 200 other keys for 64 slots with 2 probes. Nothing
// non-finite reaches a cell; pi stays within its bounds; the counters see the overflow.
TEST_F(WorldGuideCells, HardSamplesAndOverflowStayFinite) {
  constexpr uint32_t kW = 16, kH = 16, kSamples = 4 * kW * kH;
  GpuScene scene(device, providedScene("cornell-box"));
  GraphDesc desc = GraphDesc::parse(R"({
    "imports": { "samples": { "kind": "buffer" } },
    "passes": { "world": { "type": "WorldGuide",
                           "params": { "capacity": 64, "probes": 2, "maxAge": 4 } } },
    "edges": [ ["imports.samples", "world.samples"] ],
    "history": [ ["world.cells", "world.prevCells"] ],
    "outputs": ["world.cells"]
  })",
                                    "world-cells.json");
  GraphOptions options;
  options.width = kW;
  options.height = kH;
  options.scene = &scene;
  Graph graph(device, registry, *shaders, desc, options);

  HostBuffer input(device, kSamples * sizeof(Sample), "world samples");
  std::vector<Sample> samples(kSamples, Sample{});  // sourcePdf 0: no sample
  glm::vec3 up(0, 1, 0);
  size_t next = 0;
  // A dark cell: twenty black samples.
  for (int i = 0; i < 20; ++i)
    samples[next++] = sampleAt({1.0f, 0.5f, 1.0f}, up, {0, 1, 0.2f}, 0.0f);
  // A bright cell: 60 samples (a batch keeps a random 25), one of them 1e30.
  for (int i = 0; i < 60; ++i) {
    samples[next++] =
        sampleAt({-1.0f, 0.5f, 2.0f}, up, {0.1f * float(i % 5), 1, 0.2f}, i == 7 ? 1e30f : 1.0f);
  }
  // Non-finite input and a direction below the cell's hemisphere: ignored.
  float nan = std::nanf(""), inf = INFINITY;
  samples[next++] = sampleAt({nan, 0.5f, 1.0f}, up, {0, 1, 0}, 1.0f);
  samples[next++] = sampleAt({0.0f, 0.5f, 1.0f}, up, {0, 1, 0}, nan);
  samples[next++] = sampleAt({0.0f, 0.5f, 1.0f}, up, {0, 1, 0}, 1.0f, inf);
  samples[next++] = sampleAt({0.0f, 0.5f, 1.0f}, up, {0, -1, 0}, 1.0f);
  // Grazing: directions on the square's edges and corners.
  for (glm::vec3 d : {glm::vec3(1, 1e-6f, 0), glm::vec3(-1, 1e-6f, 0), glm::vec3(0, 1e-6f, 1),
                      glm::vec3(1, 1e-6f, 1)}) {
    samples[next++] = sampleAt({2.0f, 0.5f, 2.0f}, up, d, 2.0f);
  }
  // 200 more keys, spread over the room.
  for (int i = 0; i < 200; ++i) {
    samples[next++] = sampleAt({-2.5f + 0.35f * float(i % 15), 1.0f, -2.5f + 0.35f * float(i / 15)},
                               up, {0, 1, 0.3f}, 1.0f + float(i % 3));
  }
  ASSERT_LE(next, samples.size());
  input.write(std::span<const Sample>(samples));
  graph.bindImport("samples", ExternalBuffer{input.buffer().buffer, input.size()});

  for (uint32_t frame = 1; frame <= 6; ++frame) {
    graph.execute();
    std::vector<uint8_t> bytes = readBufferBytes(device, graph.buffer("world.cells"));
    ASSERT_EQ(bytes.size(), sizeof(Header) + 64 * sizeof(Cell));
    Header h;
    std::memcpy(&h, bytes.data(), sizeof h);
    EXPECT_EQ(h.capacity, 64u);
    EXPECT_EQ(h.frame, frame);
    EXPECT_GT(h.noSlot, 0u) << "200 keys cannot fit 64 slots";
    EXPECT_GT(h.overBatch, 0u) << "the bright cell gets more samples than a batch keeps";
    EXPECT_LE(h.inUse, 64u);
    EXPECT_GT(h.inUse, 32u);
    uint32_t trained = 0;
    for (uint32_t i = 0; i < 64; ++i) {
      Cell c;
      std::memcpy(&c, bytes.data() + sizeof(Header) + i * sizeof(Cell), sizeof c);
      for (float v : c.moments) ASSERT_TRUE(std::isfinite(v)) << "frame " << frame;
      for (float v : c.extra) ASSERT_TRUE(std::isfinite(v)) << "frame " << frame;
      if (c.key == 0) continue;
      EXPECT_EQ(c.key & 1u, 1u) << "keys are odd, never the empty key";
      EXPECT_GE(c.extra[1], 0.02f);
      EXPECT_LE(c.extra[1], 0.95f);
      EXPECT_LE(c.extra[2], float(frame));
      EXPECT_GE(c.extra[3], 0.0f);
      trained += c.extra[2] >= 1.0f;
    }
    if (frame >= 2) {
      EXPECT_GT(trained, 0u);
    }
  }
  // With no more samples, every cell ages out after maxAge frames.
  std::fill(samples.begin(), samples.end(), Sample{});
  input.write(std::span<const Sample>(samples));
  for (int frame = 0; frame < 6; ++frame) graph.execute();
  std::vector<uint8_t> bytes = readBufferBytes(device, graph.buffer("world.cells"));
  Header h;
  std::memcpy(&h, bytes.data(), sizeof h);
  EXPECT_EQ(h.inUse, 0u);
  EXPECT_EQ(h.binned, 0u);
}

// graphs/pg_world.json on a scene: after 12 frames the cells it uses are trained, finite and
// in range, and the memory it declares is what it was given.
TEST_F(WorldGuideCells, ShippedGraphTrainsCells) {
  GpuScene scene(device, providedScene("cornell-indirect"));
  std::ifstream in(sourceDir() / "graphs/pg_world.json");
  Json j = Json::parse(in);
  j["outputs"].push_back("world.cells");
  GraphDesc desc = GraphDesc::parse(j.dump(), "pg_world.json");
  desc.setParam("world", "capacity", 1024);
  GraphOptions options;
  options.width = 32;
  options.height = 32;
  options.scene = &scene;
  Graph graph(device, registry, *shaders, desc, options);
  for (int f = 0; f < 12; ++f) graph.execute();
  std::vector<uint8_t> bytes = readBufferBytes(device, graph.buffer("world.cells"));
  ASSERT_EQ(bytes.size(), sizeof(Header) + 1024 * sizeof(Cell));
  Header h;
  std::memcpy(&h, bytes.data(), sizeof h);
  EXPECT_GT(h.inUse, 20u);
  EXPECT_GT(h.binned, 1000u);
  uint32_t trained = 0, guiding = 0;
  for (uint32_t i = 0; i < 1024; ++i) {
    Cell c;
    std::memcpy(&c, bytes.data() + sizeof(Header) + i * sizeof(Cell), sizeof c);
    if (c.key == 0) continue;
    for (float v : c.extra) ASSERT_TRUE(std::isfinite(v));
    for (float v : c.moments) ASSERT_TRUE(std::isfinite(v));
    trained += c.extra[2] >= 1.0f;
    guiding += c.extra[1] > 0.1f;
  }
  EXPECT_GT(trained, h.inUse / 2);
  EXPECT_GT(guiding, 0u) << "some cells learned to trust their lobe";
}

}  // namespace
}  // namespace guidegraph::test
