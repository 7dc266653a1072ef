// Path guiding end to end: moving Γ between hemisphere frames and re-targeting VPLs (the GLSL,
// through a harness), and the guided graph against its unguided twin: identical before
// training, unbiased, no noisier, finite and in range over 10,000 frames, history kept on a
// static camera.
#include <algorithm>
#include <cmath>
#include <fstream>
#include <glm/glm.hpp>
#include <map>
#include <random>
#include <set>

#include "guidegraph/gpu_scene.h"
#include "guidegraph/resource.h"
#include "guidegraph/scene.h"
#include "harness.h"
#include "test_common.h"

namespace guidegraph::test {
namespace {

struct FrameCase {
  float a[4], b[4], c[4], d[4];
};
struct FrameResult {
  float moments[4], extra[4], directions[4], flags[4], empirical[4];
};

class Guiding : public GraphTest {
 protected:
  std::vector<FrameResult> run(const std::vector<FrameCase>& cases, uint32_t mode) {
    ComputeProgram program(device, *shaders, "harness/guiding_frame.comp");
    HostBuffer in(device, cases.size() * sizeof(FrameCase));
    in.write(std::span<const FrameCase>(cases));
    HostBuffer out(device, cases.size() * sizeof(FrameResult));
    program.set("cases", in.buffer());
    program.set("results", out.buffer());
    struct {
      uint32_t count, mode, pad0, pad1;
    } constants{uint32_t(cases.size()), mode, 0, 0};
    program.setConstants(constants);
    dispatchAndWait(device, program, uint32_t(cases.size()));
    return out.read<FrameResult>(cases.size());
  }

  // A frame-change case: a lobe with mean `mean` and covariance (xx, xy, yy) under `from`.
  static FrameCase lobeCase(glm::vec3 from, glm::vec3 to, glm::vec2 mean, glm::vec3 cov) {
    FrameCase c{};
    from = glm::normalize(from);
    to = glm::normalize(to);
    std::copy_n(&from.x, 3, c.a);
    std::copy_n(&to.x, 3, c.b);
    c.c[0] = mean.x;
    c.c[1] = mean.y;
    c.c[2] = cov.x + mean.x * mean.x;
    c.c[3] = cov.z + mean.y * mean.y;
    c.d[0] = cov.y + mean.x * mean.y;
    c.d[1] = 0.4f;  // pi
    c.d[2] = 7.0f;  // k
    return c;
  }
};

glm::vec3 randomUnit(std::mt19937& rng) {
  std::normal_distribution<float> n;
  return glm::normalize(glm::vec3(n(rng), n(rng), n(rng)));
}

// A lobe aimed at a world direction still aims at it after the normal (hence the frame) moves,
// and its covariance follows the map: the empirical covariance of the old Gaussian's samples
// mapped point by point matches J Σ Jᵀ. π and k are carried unchanged.
TEST_F(Guiding, FrameChangeKeepsTheLobeOnItsWorldDirection) {
  std::mt19937 rng(11);
  std::uniform_real_distribution<float> u(0.25f, 0.75f);
  std::vector<FrameCase> cases;
  while (cases.size() < 256) {
    glm::vec3 from = randomUnit(rng);
    // New normals up to ~35 degrees away, the range reprojection keeps.
    glm::vec3 to = glm::normalize(from + 0.6f * randomUnit(rng));
    cases.push_back(lobeCase(from, to, {u(rng), u(rng)}, {4e-4f, 1e-4f, 3e-4f}));
  }
  std::vector<FrameResult> results = run(cases, 0);
  int kept = 0, covarianceChecked = 0, covarianceGood = 0;
  for (size_t i = 0; i < results.size(); ++i) {
    const FrameResult& r = results[i];
    ASSERT_EQ(r.flags[1], 1.0f) << "case " << i << " is not finite";
    if (r.flags[0] == 0.0f) {
      EXPECT_EQ(r.flags[2], 1.0f) << "a refused change leaves the state as it was";
      continue;
    }
    ++kept;
    EXPECT_GT(r.directions[0], 1.0f - 1e-5f) << "case " << i << ": the mean's direction moved";
    EXPECT_FLOAT_EQ(r.extra[1], 0.4f);
    EXPECT_FLOAT_EQ(r.extra[2], 7.0f);
    // Mapped samples that all stayed inside the new square: compare covariances.
    if (r.empirical[3] < 4000.0f) continue;
    ++covarianceChecked;
    double xx = r.moments[2] - double(r.moments[0]) * r.moments[0];
    double yy = r.moments[3] - double(r.moments[1]) * r.moments[1];
    double xy = r.extra[0] - double(r.moments[0]) * r.moments[1];
    double scale = std::max(xx, yy);
    bool good = std::abs(xx - r.empirical[0]) < 0.25 * scale &&
                std::abs(yy - r.empirical[2]) < 0.25 * scale &&
                std::abs(xy - r.empirical[1]) < 0.25 * scale;
    covarianceGood += good;
  }
  EXPECT_GT(kept, 200);
  EXPECT_GT(covarianceChecked, 150);
  // Within 25% of the lobe's variance everywhere but where a lobe straddles the kink of the
  // concentric map on a diagonal of both squares at once (a Jacobian at the mean misses by
  // 2x there; the sigma points average over the kink).
  EXPECT_GE(covarianceGood, covarianceChecked * 95 / 100)
      << covarianceGood << " of " << covarianceChecked << " match";
}

// Equal normals give equal frames: the state passes unchanged (up to rounding).
TEST_F(Guiding, FrameChangeUnderTheSameNormalIsTheIdentity) {
  std::vector<FrameCase> cases{
      lobeCase({0, 0, 1}, {0, 0, 1}, {0.3f, 0.6f}, {1e-3f, 2e-4f, 5e-4f}),
      lobeCase({0.2f, -0.9f, 0.1f}, {0.2f, -0.9f, 0.1f}, {0.7f, 0.2f}, {2e-3f, -5e-4f, 1e-3f})};
  for (const FrameResult& r : run(cases, 0)) {
    ASSERT_EQ(r.flags[0], 1.0f);
    EXPECT_GT(r.directions[0], 1.0f - 1e-6f);
  }
}

// Hard cases: a normal flipped between frames (the lobe is below the new hemisphere), NaN
// normals, zero covariance, and means at the square's corners and edges (grazing directions).
// Nothing non-finite comes out, and a refused change leaves the state untouched.
TEST_F(Guiding, FrameChangeHardCasesStayFinite) {
  std::vector<FrameCase> cases;
  cases.push_back(lobeCase({0, 1, 0}, {0, -1, 0}, {0.5f, 0.5f}, {1e-3f, 0, 1e-3f}));
  FrameCase nan = lobeCase({0, 0, 1}, {0, 0, 1}, {0.5f, 0.5f}, {1e-3f, 0, 1e-3f});
  nan.b[0] = std::nanf("");
  cases.push_back(nan);
  cases.push_back(lobeCase({0, 0, 1}, {0.3f, 0, 1}, {0.5f, 0.5f}, {0, 0, 0}));
  for (glm::vec2 m : {glm::vec2(0, 0), glm::vec2(1, 1), glm::vec2(0, 1), glm::vec2(1, 0.5f),
                      glm::vec2(0.5f, 0)}) {
    cases.push_back(lobeCase({0, 0, 1}, {0.1f, 0.2f, 1}, m, {1e-3f, 0, 1e-3f}));
    cases.push_back(lobeCase({0, 0, 1}, {0, 0, -1}, m, {1e-3f, 0, 1e-3f}));
  }
  std::vector<FrameResult> results = run(cases, 0);
  EXPECT_EQ(results[0].flags[0], 0.0f) << "a flipped normal puts the lobe below the horizon";
  EXPECT_EQ(results[1].flags[0], 0.0f) << "a NaN normal is refused";
  EXPECT_EQ(results[2].flags[0], 1.0f) << "a zero covariance is still moved";
  for (size_t i = 0; i < results.size(); ++i) {
    const FrameResult& r = results[i];
    EXPECT_EQ(r.flags[1], 1.0f) << "case " << i;
    if (r.flags[0] == 0.0f) {
      EXPECT_EQ(r.flags[2], 1.0f) << "case " << i;
    }
    for (float m : r.moments) EXPECT_TRUE(std::isfinite(m)) << "case " << i;
    // Moments stay a valid (positive semi-definite) second-moment set.
    EXPECT_GE(r.moments[2] - r.moments[0] * r.moments[0], -1e-6f) << "case " << i;
    EXPECT_GE(r.moments[3] - r.moments[1] * r.moments[1], -1e-6f) << "case " << i;
  }
}

FrameCase retargetCase(glm::vec3 source, float pdf, glm::vec3 x, glm::vec3 y, glm::vec3 n) {
  FrameCase c{};
  std::copy_n(&source.x, 3, c.a);
  c.a[3] = pdf;
  std::copy_n(&x.x, 3, c.b);
  std::copy_n(&y.x, 3, c.c);
  std::copy_n(&n.x, 3, c.d);
  return c;
}

// A neighbour's VPL re-targeted to x: the density converts through area measure at y.
TEST_F(Guiding, RetargetedPdfConvertsThroughTheHitPoint) {
  glm::vec3 y(0, 0, 0), n(0, 0, 1);
  std::vector<FrameCase> cases{
      // Own pixel: unchanged.
      retargetCase({0.3f, 0.2f, 1}, 2.5f, {0.3f, 0.2f, 1}, y, n),
      // Twice as far along the same line: four times the solid-angle density.
      retargetCase({0.3f, 0.2f, 1}, 2.5f, {0.6f, 0.4f, 2}, y, n),
      // Same distance, different cosines: cos(source) / cos(x).
      retargetCase({0, 0, 1}, 1.0f, {std::sqrt(0.5f), 0, std::sqrt(0.5f)}, y, n),
      // x in y's tangent plane: no density (not infinity).
      retargetCase({0, 0, 1}, 1.0f, {1, 0, 0}, y, n),
      // x at y: undefined, 0.
      retargetCase({0, 0, 1}, 1.0f, y, y, n),
      // A flipped normal at y gives the same density (|cos|).
      retargetCase({0.3f, 0.2f, 1}, 2.5f, {0.6f, 0.4f, 2}, y, -n),
  };
  std::vector<FrameResult> r = run(cases, 1);
  EXPECT_NEAR(r[0].flags[0], 2.5f, 1e-5f);
  EXPECT_NEAR(r[1].flags[0], 10.0f, 1e-4f);
  EXPECT_NEAR(r[2].flags[0], 1.0f / std::sqrt(0.5f), 1e-4f);
  EXPECT_EQ(r[3].flags[0], 0.0f);
  EXPECT_EQ(r[4].flags[0], 0.0f);
  EXPECT_NEAR(r[5].flags[0], 10.0f, 1e-4f);
  // Reciprocity: converting there and back returns the density.
  std::vector<FrameCase> back{retargetCase({0.6f, 0.4f, 2}, r[1].flags[0], {0.3f, 0.2f, 1}, y, n)};
  EXPECT_NEAR(run(back, 1)[0].flags[0], 2.5f, 1e-4f);
}

// ---- The guided graph ----------------------------------------------------------------------

// graphs/<name>.json with extra marked outputs and parameter overrides.
GraphDesc shippedGraph(const std::string& name, const std::vector<std::string>& outputs,
                       const std::vector<std::tuple<std::string, std::string, Json>>& params = {}) {
  std::ifstream in(sourceDir() / "graphs" / (name + ".json"));
  Json j = Json::parse(in);
  for (const std::string& o : outputs) j["outputs"].push_back(o);
  GraphDesc desc = GraphDesc::parse(j.dump(), name + ".json");
  for (const auto& [pass, param, value] : params) desc.setParam(pass, param, value);
  return desc;
}

// graphs/<name>.json as written.
Json shippedGraphJson(const std::string& name) {
  std::ifstream in(sourceDir() / "graphs" / (name + ".json"));
  return Json::parse(in);
}

// The shipped graphs are twins: PG/PT compares pg.json with pt.json and pg_svgf.json with
// pt_svgf.json, and the variants add passes to pg.json. So each differs from its twin only in
// its switches (trace.guiding, trace.worldGuiding) and its description; and a pass that a
// variant shares with pg.json has pg.json's parameters.
TEST(ShippedGraphs, TwinsDifferOnlyInTheirSwitches) {
  auto withoutSwitches = [](Json graph) {
    graph.erase("name");
    graph.erase("description");
    Json& trace = graph["passes"]["trace"]["params"];
    trace.erase("guiding");
    trace.erase("worldGuiding");
    return graph;
  };
  for (auto [unguided, guided] : {std::pair{"pt", "pg"}, {"pt_svgf", "pg_svgf"}}) {
    EXPECT_EQ(withoutSwitches(shippedGraphJson(unguided)),
              withoutSwitches(shippedGraphJson(guided)))
        << unguided << ".json is not " << guided << ".json with guiding off";
    EXPECT_FALSE(shippedGraphJson(unguided)["passes"]["trace"]["params"].value("guiding", true));
  }
  Json base = withoutSwitches(shippedGraphJson("pg"));
  for (const char* variant : {"pg_svgf", "pg_world", "pg_world_svgf", "pg_debug"}) {
    Json graph = withoutSwitches(shippedGraphJson(variant));
    for (const auto& [name, pass] : base["passes"].items()) {
      ASSERT_TRUE(graph["passes"].contains(name)) << variant << ".json lacks pass " << name;
      EXPECT_EQ(graph["passes"][name], pass) << variant << ".json: pass " << name;
    }
  }
  // pg_separate.json is pg.json with the two passes MixtureUpdate fuses (Reproject before the
  // trace, MixtureTrain after it): the same training and trace, pass for pass.
  Json separate = withoutSwitches(shippedGraphJson("pg_separate"));
  EXPECT_EQ(separate["passes"]["train"]["type"], "MixtureTrain");
  EXPECT_EQ(separate["passes"]["reproject"]["type"], "Reproject");
  for (const char* name : {"gbuffer", "train", "trace", "tonemap"}) {
    EXPECT_EQ(separate["passes"][name].value("params", Json::object()),
              base["passes"][name].value("params", Json::object()))
        << "pg_separate.json: pass " << name;
  }
}

// Parameter overrides giving every guiding pass of pg.json `lobes` Gaussians.
std::vector<std::tuple<std::string, std::string, Json>> withLobes(int lobes) {
  return {{"trace", "lobes", lobes}, {"train", "lobes", lobes}};
}

class GuidedGraph : public GraphTest {
 protected:
  std::unique_ptr<Graph> build(GpuScene& scene, const GraphDesc& desc, uint32_t w, uint32_t h,
                               uint32_t seed = 1) {
    GraphOptions options;
    options.width = w;
    options.height = h;
    options.scene = &scene;
    options.seed = seed;
    return std::make_unique<Graph>(device, registry, *shaders, desc, options);
  }
};

// Lobe counts that disagree between the guiding passes fail at compile time on the edge that
// joins them, and more than one lobe needs the stepwise rule; both name the file and the cause.
TEST_F(GuidedGraph, LobeCountsMustAgree) {
  GpuScene scene(device, providedScene("cornell-box"));
  auto message = [&](const std::vector<std::tuple<std::string, std::string, Json>>& params) {
    try {
      build(scene, shippedGraph("pg", {}, params), 8, 8);
    } catch (const Error& e) {
      return std::string(e.what());
    }
    return std::string("no error");
  };
  EXPECT_THAT(message({{"train", "lobes", 2}}),
              ::testing::HasSubstr("pg.json: edges[10]: layer mismatch: 'train.mixtureMoments' has "
                                   "2 array layers but 'trace.mixtureMoments' expects 1"));
  auto paper = withLobes(2);
  paper.push_back({"train", "rule", "paper"});
  EXPECT_THAT(message(paper), ::testing::HasSubstr("lobes > 1 needs rule \"stepwise\""));
  EXPECT_EQ(message(withLobes(4)), "no error");
}

// Unguided, the mixture passes are culled; guided, they run.
TEST_F(GuidedGraph, UnguidedTwinCullsTheMixturePasses) {
  GpuScene scene(device, providedScene("cornell-box"));
  auto pt = build(scene, shippedGraph("pt", {}), 8, 8);
  auto pg = build(scene, shippedGraph("pg", {}), 8, 8);
  EXPECT_THAT(pt->culledPasses(), ::testing::UnorderedElementsAre("train"));
  EXPECT_THAT(pg->culledPasses(), ::testing::IsEmpty());
  EXPECT_THAT(pg->executionOrder(), ::testing::ElementsAre("gbuffer", "train", "trace", "tonemap"));
}

// Before any epoch is trained (k = 0 everywhere) the guided tracer samples the BRDF only, so
// its first frame is the unguided frame, bit for bit (same seed, same random numbers).
TEST_F(GuidedGraph, FirstFrameEqualsTheUnguidedFrame) {
  GpuScene scene(device, providedScene("cornell-box"));
  for (const char* guided : {"pg", "pg_world"}) {
    SCOPED_TRACE(guided);
    auto pt = build(scene, shippedGraph("pt", {}), 24, 24);
    auto pg = build(scene, shippedGraph(guided, {}), 24, 24);
    pt->execute();
    pg->execute();
    std::vector<float> a = readTexture(device, pt->texture("trace.color"));
    std::vector<float> b = readTexture(device, pg->texture("trace.color"));
    EXPECT_EQ(a, b);
    // And once trained, it differs (the lobe is in use).
    for (int f = 0; f < 4; ++f) {
      pg->execute();
      pt->execute();
    }
    EXPECT_NE(readTexture(device, pt->texture("trace.color")),
              readTexture(device, pg->texture("trace.color")));
  }
}

// Amortised training (train.interval 2): each 8x8 tile trains in every other frame, the tiles
// staggered, and keeps its state otherwise; so after 6 frames (5 of them training, on the
// VPLs of frames 0 to 4) every lit pixel has k = 3 or 2 (tiles of both phases, one k per
// tile), where every frame's training gives k = 5. With freshEpochs 3 a pixel trains every
// frame until k = 3, then in turn: k = 4 everywhere. The kept states stay finite.
TEST_F(GuidedGraph, AmortisedTrainingTrainsEachTileInTurn) {
  GpuScene scene(device, providedScene("cornell-box"));
  constexpr uint32_t kSize = 32;
  struct Schedule {
    int interval;
    double freshEpochs;
    std::set<float> ks;
  };
  for (const Schedule& schedule :
       {Schedule{1, 0.0, {5.0f}}, Schedule{2, 0.0, {2.0f, 3.0f}}, Schedule{2, 3.0, {4.0f}}}) {
    SCOPED_TRACE("interval " + std::to_string(schedule.interval) + ", freshEpochs " +
                 std::to_string(schedule.freshEpochs));
    auto pg = build(scene,
                    shippedGraph("pg", {"train.mixtureState", "gbuffer.posW"},
                                 {{"train", "interval", schedule.interval},
                                  {"train", "freshEpochs", schedule.freshEpochs}}),
                    kSize, kSize);
    for (int f = 0; f < 6; ++f) pg->execute();
    std::vector<float> state = readTexture(device, pg->texture("train.mixtureState"));
    std::vector<float> pos = readTexture(device, pg->texture("gbuffer.posW"));
    std::map<uint32_t, std::set<float>> kByTile;
    for (uint32_t y = 0; y < kSize; ++y) {
      for (uint32_t x = 0; x < kSize; ++x) {
        size_t i = size_t(y) * kSize + x;
        ASSERT_TRUE(std::isfinite(state[4 * i + 1]) && std::isfinite(state[4 * i + 3]));
        if (pos[4 * i + 3] == 0.0f) continue;
        kByTile[(y / 8) * (kSize / 8) + x / 8].insert(state[4 * i + 2]);
      }
    }
    std::set<float> ks;
    for (const auto& [tile, k] : kByTile) {
      EXPECT_EQ(k.size(), 1u) << "tile " << tile << " trained in part";
      ks.insert(k.begin(), k.end());
    }
    EXPECT_EQ(ks, schedule.ks);
  }
}

// Amortised training (pg.json: each tile in one frame of 8 once its history is 8 epochs old)
// is the same training spread over more frames: on a static scene, after 96 frames its
// pixels have trained about 19 epochs (8 in a row, then one in 8), and they hold the mixture
// that training every tile every frame holds after as many epochs (20 frames). Over the lit
// pixels: pi's mean within 0.03 of full training's, the lobes' mean positions in the square
// within 0.02 on average, and per pixel (two noisy online fits) a median distance under
// 0.08, a tenth of the square. A schedule that froze the settled pixels, or trained them on
// another frame's VPLs or pixels, would not.
TEST_F(GuidedGraph, AmortisedTrainingConvergesToFullTraining) {
  GpuScene scene(device, providedScene("cornell-box"));
  constexpr uint32_t kSize = 32;
  std::vector<float> state[2], moments[2];
  for (int amortised = 0; amortised < 2; ++amortised) {
    std::vector<std::tuple<std::string, std::string, Json>> params;
    if (!amortised) params = {{"train", "interval", 1}, {"train", "freshEpochs", 0.0}};
    auto pg =
        build(scene, shippedGraph("pg", {"train.mixtureState", "train.mixtureMoments"}, params),
              kSize, kSize);
    for (int f = 0; f < (amortised ? 96 : 20); ++f) pg->execute();
    state[amortised] = readTexture(device, pg->texture("train.mixtureState"));
    moments[amortised] = readTexture(device, pg->texture("train.mixtureMoments"));
  }
  double piSum[2] = {0, 0}, meanX[2] = {0, 0}, meanY[2] = {0, 0};
  std::vector<double> distances;
  size_t lit = 0;
  for (size_t i = 0; i < state[0].size() / 4; ++i) {
    // k: 19 for full training; 18 to 20 amortised (where the tile's turns fall).
    bool trainedBoth =
        state[0][4 * i + 2] == 19.0f && std::abs(state[1][4 * i + 2] - 19.0f) <= 1.0f;
    if (!trainedBoth || !(state[0][4 * i + 3] > 0.0f)) continue;  // k, mean weight
    ++lit;
    for (int a = 0; a < 2; ++a) {
      piSum[a] += state[a][4 * i + 1];
      meanX[a] += moments[a][4 * i + 0];
      meanY[a] += moments[a][4 * i + 1];
    }
    distances.push_back(std::hypot(moments[0][4 * i] - moments[1][4 * i],
                                   moments[0][4 * i + 1] - moments[1][4 * i + 1]));
  }
  ASSERT_GT(lit, 500u);
  EXPECT_NEAR(piSum[1] / lit, piSum[0] / lit, 0.03);
  EXPECT_NEAR(meanX[1] / lit, meanX[0] / lit, 0.02);
  EXPECT_NEAR(meanY[1] / lit, meanY[0] / lit, 0.02);
  std::nth_element(distances.begin(), distances.begin() + distances.size() / 2, distances.end());
  EXPECT_LT(distances[distances.size() / 2], 0.08);
}

// MixtureTrain reads the window from shared memory (GPUs) or straight from the VPL buffer (CPU
// devices): the same samples in the same order, so the same trained state bit for bit, here
// at a size whose tiles overhang the image (the windows of edge pixels leave it), for the
// default 7x7 window and the paper's 5x5.
TEST_F(GuidedGraph, SharedAndDirectWindowReadsTrainAlike) {
  GpuScene scene(device, providedScene("glossy-floor"));  // geometry up to every edge
  for (int window : {5, 7}) {
    SCOPED_TRACE("window " + std::to_string(window));
    std::vector<float> trained[2];
    const char* preloads[2] = {"shared", "direct"};
    for (int i = 0; i < 2; ++i) {
      auto pg =
          build(scene,
                shippedGraph("pg_separate", {"train.mixtureMoments", "train.mixtureState"},
                             {{"train", "preload", preloads[i]}, {"train", "window", window}}),
                27, 21);
      for (int f = 0; f < 4; ++f) pg->execute();
      trained[i] = readTexture(device, pg->texture("train.mixtureMoments"));
      std::vector<float> state = readTexture(device, pg->texture("train.mixtureState"));
      trained[i].insert(trained[i].end(), state.begin(), state.end());
    }
    EXPECT_EQ(trained[0], trained[1]);
    EXPECT_NE(std::count(trained[1].begin(), trained[1].end(), 0.0f), ptrdiff_t(trained[1].size()));
  }
}

// The world cells' cap at glossy vertices (trace.worldGlossyMaxWeight) acts wherever the BRDF
// is glossy: on the Glossy Sponza every surface is (roughness 0.15), so at 0 the world guide
// never samples and its frames are the unguided tracer's bit for bit; at the default cap the
// trained cells are used and the frames differ.
TEST_F(GuidedGraph, WorldGlossyCapActsAtEveryGlossyVertex) {
  GpuScene scene(device, providedScene("sponza-glossy"));
  auto pt = build(scene, shippedGraph("pt", {}), 24, 16);
  auto closed =
      build(scene,
            shippedGraph("pg_world", {},
                         {{"trace", "guiding", false}, {"trace", "worldGlossyMaxWeight", 0.0}}),
            24, 16);
  auto open = build(scene, shippedGraph("pg_world", {}, {{"trace", "guiding", false}}), 24, 16);
  bool differs = false;
  for (int f = 0; f < 6; ++f) {
    pt->execute();
    closed->execute();
    open->execute();
    std::vector<float> unguided = readTexture(device, pt->texture("trace.color"));
    EXPECT_EQ(readTexture(device, closed->texture("trace.color")), unguided) << "frame " << f;
    differs = differs || readTexture(device, open->texture("trace.color")) != unguided;
  }
  EXPECT_TRUE(differs) << "the world guide never sampled a glossy vertex at the default cap";
}

// A static camera keeps every pixel's history: trained every frame (interval 1), after 12
// frames k has counted every frame but the first, which has no VPLs of a previous frame to
// train on (the stepwise rule of pg.json), or reached kMax (the paper's rule), wherever there
// is geometry that received light, and pi stays within its bounds (pg.json caps it at 0.75).
TEST_F(GuidedGraph, StaticCameraKeepsAndTrainsHistory) {
  GpuScene scene(device, providedScene("cornell-box"));
  for (bool paperRule : {false, true}) {
    SCOPED_TRACE(paperRule ? "the paper's rule" : "pg.json's rule");
    std::vector<std::tuple<std::string, std::string, Json>> params{{"train", "interval", 1}};
    if (paperRule) params.push_back({"train", "rule", "paper"});
    auto pg =
        build(scene, shippedGraph("pg", {"train.mixtureState", "gbuffer.posW"}, params), 32, 32);
    for (int f = 0; f < 12; ++f) pg->execute();
    std::vector<float> state = readTexture(device, pg->texture("train.mixtureState"));
    std::vector<float> pos = readTexture(device, pg->texture("gbuffer.posW"));
    size_t geometry = 0, trained = 0;
    for (size_t i = 0; i < state.size() / 4; ++i) {
      float pi = state[4 * i + 1], k = state[4 * i + 2];
      EXPECT_GE(pi, 0.02f);
      EXPECT_LE(pi, paperRule ? 0.95f : 0.75f * 1.001f) << "pg.json's train.maxWeight is 0.75";
      if (pos[4 * i + 3] == 0.0f) continue;
      ++geometry;
      trained += k == (paperRule ? 10.0f : 11.0f);
    }
    ASSERT_GT(geometry, 500u);
    EXPECT_GE(trained, geometry * 95 / 100);
  }
}

// A wider training window (7x7, 9x9: up to 25 lit VPLs batched, the dark ones counted) trains
// every lit pixel every frame (interval 1) with pi in range and nothing non-finite; other sizes are
// refused by name.
TEST_F(GuidedGraph, WiderWindowsTrainAndOtherSizesAreRefused) {
  GpuScene scene(device, providedScene("cornell-box"));
  for (int window : {7, 9}) {
    SCOPED_TRACE("window " + std::to_string(window));
    auto pg =
        build(scene,
              shippedGraph("pg", {"train.mixtureState", "train.mixtureMoments", "gbuffer.posW"},
                           {{"train", "window", window}, {"train", "interval", 1}}),
              32, 32);
    for (int f = 0; f < 12; ++f) pg->execute();
    std::vector<float> state = readTexture(device, pg->texture("train.mixtureState"));
    std::vector<float> moments = readTexture(device, pg->texture("train.mixtureMoments"));
    std::vector<float> pos = readTexture(device, pg->texture("gbuffer.posW"));
    size_t geometry = 0, trained = 0;
    for (size_t i = 0; i < state.size() / 4; ++i) {
      for (int c = 0; c < 4; ++c) {
        ASSERT_TRUE(std::isfinite(state[4 * i + c]) && std::isfinite(moments[4 * i + c]));
      }
      float pi = state[4 * i + 1];
      EXPECT_GE(pi, 0.02f);
      EXPECT_LE(pi, 0.75f * 1.001f);
      if (pos[4 * i + 3] == 0.0f) continue;
      ++geometry;
      trained += state[4 * i + 2] == 11.0f;  // every frame but the first
    }
    ASSERT_GT(geometry, 500u);
    EXPECT_GE(trained, geometry * 95 / 100);
  }
  try {
    build(scene, shippedGraph("pg", {}, {{"train", "window", 6}}), 8, 8);
    ADD_FAILURE() << "window 6 was accepted";
  } catch (const Error& e) {
    EXPECT_THAT(e.what(), ::testing::HasSubstr("MixtureUpdate.window: expected 5, 7 or 9, got 6"));
  }
}

// On glossy surfaces the learned lobe follows the view, so a camera move that turns the view
// direction starts their history again; view-independent (diffuse) history survives it.
TEST_F(GuidedGraph, GlossyHistoryRestartsWhenTheViewTurns) {
  auto scene = providedScene("cornell-box");
  GpuScene gpu(device, scene);
  auto trainedAfterMove = [&](double glossyRoughness) {
    auto pg = build(
        gpu,
        shippedGraph("pg", {"train.mixtureState", "gbuffer.posW"},
                     {{"train", "glossyRoughness", glossyRoughness}, {"train", "interval", 1}}),
        32, 32);
    Camera c = scene->camera;
    for (int f = 0; f < 12; ++f) pg->execute();
    // One unit sideways: the box (5.5 units wide, 8 to 14 away) turns by 4 to 7 degrees.
    glm::vec3 side(1.0f, 0.0f, 0.0f);
    c.position += side;
    c.target += side;
    pg->setCamera(c);
    pg->execute();
    std::vector<float> state = readTexture(device, pg->texture("train.mixtureState"));
    std::vector<float> pos = readTexture(device, pg->texture("gbuffer.posW"));
    size_t geometry = 0, trained = 0;
    for (size_t i = 0; i < state.size() / 4; ++i) {
      if (pos[4 * i + 3] == 0.0f) continue;
      ++geometry;
      trained += state[4 * i + 2] >= 9.0f;
    }
    return double(trained) / double(std::max<size_t>(geometry, 1));
  };
  // Every material counts as glossy: nearly all history restarts (k <= 1 after the move).
  EXPECT_LT(trainedAfterMove(1.5), 0.05);
  // None does: the same move keeps most of it (only disoccluded pixels start again).
  EXPECT_GT(trainedAfterMove(0.0), 0.8);
}

// Per-block means of many frames of the guided tracer against the unguided one (same path
// depth): equal within their confidence intervals on every provided scene. Each block's
// per-frame mean is one sample; 4.5 standard errors keeps the 9 blocks x 4 scenes from false
// alarms while a real bias of a few percent shows.
TEST_F(GuidedGraph, UnbiasedOnEveryProvidedScene) {
  constexpr uint32_t kW = 32, kH = 18, kFrames = 64, kBlocks = 3;
  struct Case {
    const char* scene;
    int lobes;
    bool paperRule;
    const char* graph = "pg";
    int worldCapacity = 0;   // pg_world: 0 keeps the graph's
    double offWeight = 0.0;  // trace.guidingOffWeight
    int worldInterval = 1;   // pg_world: world.sampleInterval
  };
  const Case cases[] = {{"cornell-box", 1, false},
                        {"sponza", 1, false},
                        {"sponza-glossy", 1, false},
                        {"shaderball", 1, false},
                        {"ajar-door", 1, false},
                        {"cornell-indirect", 1, false},
                        {"glossy-floor", 1, false},
                        {"ajar-door", 2, false},
                        {"cornell-indirect", 4, false},
                        {"glossy-floor", 1, true},
                        // The world-space guide at the later vertices, and with a grid so
                        // small (64 cells) that keys collide and overflow all the time.
                        {"ajar-door", 1, false, "pg_world"},
                        {"cornell-indirect", 1, false, "pg_world"},
                        {"glossy-floor", 1, false, "pg_world"},
                        // Every surface glossy: each world cell's pi capped at sampling.
                        {"sponza-glossy", 1, false, "pg_world"},
                        {"cornell-box", 1, false, "pg_world", 64},
                        // Issue 28's options: pixels and cells traced unguided where pi is
                        // small, the world guide's binning amortised, and the paper's pass
                        // structure with the same amortised training.
                        {"glossy-floor", 1, false, "pg", 0, 0.05},
                        {"cornell-indirect", 1, false, "pg_world", 0, 0.05, 4},
                        {"cornell-box", 1, false, "pg_separate"}};
  for (const Case& c : cases) {
    std::string name = c.scene;
    SCOPED_TRACE(
        name + ", " + c.graph + ", " + std::to_string(c.lobes) + " lobe(s)" +
        (c.paperRule ? ", the paper's rule" : "") +
        (c.worldCapacity ? ", " + std::to_string(c.worldCapacity) + " cells" : "") +
        (c.offWeight > 0.0 ? ", guidingOffWeight " + std::to_string(c.offWeight) : "") +
        (c.worldInterval > 1 ? ", world.sampleInterval " + std::to_string(c.worldInterval) : ""));
    GpuScene scene(device, providedScene(name));
    auto guidedParams = withLobes(c.lobes);
    if (c.paperRule) guidedParams.push_back({"train", "rule", "paper"});
    if (c.worldCapacity) guidedParams.push_back({"world", "capacity", c.worldCapacity});
    if (c.offWeight > 0.0) guidedParams.push_back({"trace", "guidingOffWeight", c.offWeight});
    if (c.worldInterval > 1) guidedParams.push_back({"world", "sampleInterval", c.worldInterval});
    std::vector<std::vector<double>> perFrame[2];
    for (int guided = 0; guided < 2; ++guided) {
      auto graph =
          build(scene, guided ? shippedGraph(c.graph, {}, guidedParams) : shippedGraph("pt", {}),
                kW, kH, 7 + guided);
      for (uint32_t f = 0; f < kFrames; ++f) {
        graph->execute();
        std::vector<float> c = readTexture(device, graph->texture("trace.color"));
        std::vector<double> blocks(kBlocks * kBlocks, 0.0);
        for (uint32_t y = 0; y < kH; ++y) {
          for (uint32_t x = 0; x < kW; ++x) {
            const float* p = &c[(size_t(y) * kW + x) * 4];
            ASSERT_TRUE(std::isfinite(p[0]) && std::isfinite(p[1]) && std::isfinite(p[2]));
            blocks[(y * kBlocks / kH) * kBlocks + x * kBlocks / kW] +=
                0.2126 * p[0] + 0.7152 * p[1] + 0.0722 * p[2];
          }
        }
        perFrame[guided].push_back(blocks);
      }
    }
    for (uint32_t b = 0; b < kBlocks * kBlocks; ++b) {
      double mean[2], var[2];
      for (int g = 0; g < 2; ++g) {
        double s = 0, s2 = 0;
        for (const auto& f : perFrame[g]) {
          s += f[b];
          s2 += f[b] * f[b];
        }
        mean[g] = s / kFrames;
        var[g] = std::max(s2 / kFrames - mean[g] * mean[g], 0.0) / (kFrames - 1);
      }
      double sigma = std::sqrt(var[0] + var[1]);
      EXPECT_LE(std::abs(mean[1] - mean[0]), 4.5 * sigma + 1e-6 * mean[0])
          << "block " << b << ": guided " << mean[1] << ", unguided " << mean[0];
    }
  }
}

// Per-pixel variance over frames once trained: the guided tracer is never noisier than the
// unguided one (robust MIS), and on the Cornell box's indirect light it is less noisy.
TEST_F(GuidedGraph, TrainedGuidingIsNoNoisier) {
  constexpr uint32_t kSize = 32, kTrain = 24, kFrames = 48;
  GpuScene scene(device, providedScene("cornell-box"));
  double variance[2];
  for (int guided = 0; guided < 2; ++guided) {
    auto graph = build(scene, shippedGraph(guided ? "pg" : "pt", {}), kSize, kSize, 3);
    for (uint32_t f = 0; f < kTrain; ++f) graph->execute();
    std::vector<double> s(kSize * kSize, 0.0), s2(kSize * kSize, 0.0);
    for (uint32_t f = 0; f < kFrames; ++f) {
      graph->execute();
      std::vector<float> c = readTexture(device, graph->texture("trace.color"));
      for (size_t i = 0; i < s.size(); ++i) {
        double l = 0.2126 * c[4 * i] + 0.7152 * c[4 * i + 1] + 0.0722 * c[4 * i + 2];
        s[i] += l;
        s2[i] += l * l;
      }
    }
    double total = 0;
    for (size_t i = 0; i < s.size(); ++i) {
      double m = s[i] / kFrames;
      total += std::max(s2[i] / kFrames - m * m, 0.0);
    }
    variance[guided] = total / double(s.size());
  }
  RecordProperty("variance_pt", std::to_string(variance[0]));
  RecordProperty("variance_pg", std::to_string(variance[1]));
  EXPECT_LT(variance[1], variance[0]) << "guided " << variance[1] << ", unguided " << variance[0];
}

// 10,000 frames on a small image with the camera moving back and forth (reprojection,
// rejection and re-training all the time), with one lobe, with two, and with the world-space
// guide: Accumulate sums every frame's colour (and, with one lobe, Γ), and a single NaN or Inf
// in any frame would stay in the sum; Γ itself is read back every 10th frame: finite, the
// lobes' pi in total within [0.02, 0.95], k and the mean weight in range; so are the world
// guide's cells, read every 100th frame. The world-space guide runs on the glossy floor with
// its sun swinging back and forth as well (a moving light).
TEST_F(GuidedGraph, StaysFiniteAndInRangeOver10000Frames) {
  auto cornell = providedScene("cornell-box"), glossy = providedScene("glossy-floor");
  GpuScene cornellGpu(device, cornell), glossyGpu(device, glossy);
  struct Variant {
    const char* graph;
    int lobes;
  };
  for (Variant v : {Variant{"pg", 1}, Variant{"pg", 2}, Variant{"pg_world", 1}}) {
    int lobes = v.lobes;
    bool world = std::string(v.graph) == "pg_world";
    const std::shared_ptr<const Scene>& scene = world ? glossy : cornell;
    GpuScene& gpu = world ? glossyGpu : cornellGpu;
    SCOPED_TRACE(std::string(v.graph) + ", " + std::to_string(lobes) + " lobe(s)");
    std::ifstream in(sourceDir() / "graphs" / (std::string(v.graph) + ".json"));
    Json j = Json::parse(in);
    j["passes"]["sumColor"] = {{"type", "Accumulate"}};
    j["edges"].push_back({"trace.color", "sumColor.input"});
    std::vector<std::string> sums{"sumColor.output"};
    if (lobes == 1) {
      j["passes"]["sumState"] = {{"type", "Accumulate"}};
      j["passes"]["sumMoments"] = {{"type", "Accumulate"}};
      j["edges"].push_back({"train.mixtureState", "sumState.input"});
      j["edges"].push_back({"train.mixtureMoments", "sumMoments.input"});
      sums.insert(sums.end(), {"sumState.output", "sumMoments.output"});
    }
    for (const std::string& o : sums) j["outputs"].push_back(o);
    for (const char* o : {"train.mixtureState", "train.mixtureMoments"}) j["outputs"].push_back(o);
    if (world) j["outputs"].push_back("world.cells");
    GraphDesc desc = GraphDesc::parse(j.dump(), "pg-sums.json");
    for (const auto& [pass, param, value] : withLobes(lobes)) desc.setParam(pass, param, value);
    if (world) desc.setParam("world", "capacity", 1024);
    auto graph = build(gpu, desc, 8, 8);
    Camera base = scene->camera;
    for (uint32_t f = 0; f < 10000; ++f) {
      Camera c = base;
      float t = float(f % 64) / 64.0f;
      c.position += glm::vec3(0.3f * std::sin(6.2831853f * t), 0.0f, 0.0f);
      graph->setCamera(c);
      if (world) {
        Sun sun = *scene->sun;
        float a = 0.4f * std::sin(6.2831853f * float(f % 97) / 97.0f);
        glm::vec3 d = sun.direction;
        sun.direction = {std::cos(a) * d.x + std::sin(a) * d.z, d.y,
                         -std::sin(a) * d.x + std::cos(a) * d.z};
        gpu.setSun(sun);
      }
      graph->execute();
      if (world && (f + 1) % 100 == 0) {
        // Cells: 64-byte header, then 48 bytes each (key, age, count, 0; moments; extra).
        std::vector<float> cells = readBuffer<float>(device, graph->buffer("world.cells"));
        for (size_t i = 16; i + 12 <= cells.size(); i += 12) {
          for (size_t k = 4; k < 12; ++k) ASSERT_TRUE(std::isfinite(cells[i + k])) << "frame " << f;
          ASSERT_GE(cells[i + 9], 0.02f * 0.999f) << "frame " << f;
          ASSERT_LE(cells[i + 9], 0.95f * 1.001f) << "frame " << f;
          ASSERT_GE(cells[i + 11], 0.0f) << "frame " << f;
        }
      }
      if ((f + 1) % 10 != 0) continue;
      std::vector<float> state = readTexture(device, graph->texture("train.mixtureState"));
      std::vector<float> moments = readTexture(device, graph->texture("train.mixtureMoments"));
      for (float v : moments) ASSERT_TRUE(std::isfinite(v)) << "frame " << f;
      size_t pixels = state.size() / 4 / size_t(lobes);
      for (size_t i = 0; i < pixels; ++i) {
        float pi = 0.0f;
        for (int l = 0; l < lobes; ++l) {
          const float* texel = &state[(size_t(l) * pixels + i) * 4];
          for (int c4 = 0; c4 < 4; ++c4) ASSERT_TRUE(std::isfinite(texel[c4])) << "frame " << f;
          pi += texel[1];
          ASSERT_GE(texel[2], 0.0f) << "frame " << f;
          ASSERT_LE(texel[2], 65536.0f) << "frame " << f;
          ASSERT_GE(texel[3], 0.0f) << "frame " << f;
        }
        // A new history holds the initial pi in every layer (unused until trained).
        ASSERT_GE(pi, 0.02f * 0.999f) << "frame " << f;
        ASSERT_LE(pi, 0.95f * 1.001f) << "frame " << f;
      }
    }
    for (const std::string& sum : sums) {
      for (float v : readTexture(device, graph->texture(sum)))
        ASSERT_TRUE(std::isfinite(v)) << sum << " saw a non-finite value";
    }
  }
}

}  // namespace
}  // namespace guidegraph::test
