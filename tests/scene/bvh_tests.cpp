// BVH: structure invariants, equality with brute force on the real scenes, build timings.

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <random>

#include "test_util.h"

namespace guidegraph::test {
namespace {

// Every triangle is in at least one leaf (exactly one without spatial splits) and never twice
// in one; children lie inside their parents; leaves are small and their boxes touch their
// triangles (hold them whole, without spatial splits).
void checkBinaryTree(const Bvh& bvh, size_t triangleCount, uint32_t maxLeaf, bool spatial) {
  ASSERT_EQ(bvh.triangles.size(), bvh.stats.referenceCount);
  std::vector<int> seen(triangleCount, 0);
  for (const BvhTriangle& t : bvh.triangles) {
    ASSERT_LT(t.triangleIndex, triangleCount);
    ++seen[t.triangleIndex];
  }
  if (spatial) {
    EXPECT_TRUE(std::all_of(seen.begin(), seen.end(), [](int n) { return n >= 1; }));
  } else {
    EXPECT_EQ(bvh.triangles.size(), triangleCount);
    EXPECT_TRUE(std::all_of(seen.begin(), seen.end(), [](int n) { return n == 1; }));
  }

  size_t covered = 0;
  std::vector<std::pair<uint32_t, uint32_t>> stack{{0, 0}};
  uint32_t maxDepth = 0;
  while (!stack.empty()) {
    auto [index, depth] = stack.back();
    stack.pop_back();
    maxDepth = std::max(maxDepth, depth);
    const BvhBinaryNode& n = bvh.binaryNodes.at(index);
    if (n.isLeaf()) {
      EXPECT_LE(n.triangleCount(), maxLeaf);
      std::vector<uint32_t> inLeaf;
      for (uint32_t i = n.leftOrFirst; i < n.leftOrFirst + n.triangleCount(); ++i) {
        const BvhTriangle& t = bvh.triangles.at(i);
        inLeaf.push_back(t.triangleIndex);
        glm::vec3 lo = glm::min(t.v0, glm::min(t.v1, t.v2));
        glm::vec3 hi = glm::max(t.v0, glm::max(t.v1, t.v2));
        if (spatial) {
          // A clipped piece: the leaf's box lies within the triangle's and is not empty.
          EXPECT_TRUE(glm::all(glm::lessThanEqual(n.boundsMin, n.boundsMax)));
        } else {
          EXPECT_TRUE(glm::all(glm::greaterThanEqual(lo, n.boundsMin)));
          EXPECT_TRUE(glm::all(glm::lessThanEqual(hi, n.boundsMax)));
        }
        EXPECT_TRUE(glm::all(glm::lessThanEqual(lo, n.boundsMax)));
        EXPECT_TRUE(glm::all(glm::greaterThanEqual(hi, n.boundsMin)));
      }
      std::sort(inLeaf.begin(), inLeaf.end());
      EXPECT_EQ(std::adjacent_find(inLeaf.begin(), inLeaf.end()), inLeaf.end());
      covered += n.triangleCount();
      continue;
    }
    EXPECT_LT(n.splitAxis(), 3u);
    for (uint32_t c : {n.leftOrFirst, n.leftOrFirst + 1}) {
      const BvhBinaryNode& child = bvh.binaryNodes.at(c);
      EXPECT_TRUE(glm::all(glm::greaterThanEqual(child.boundsMin, n.boundsMin)));
      EXPECT_TRUE(glm::all(glm::lessThanEqual(child.boundsMax, n.boundsMax)));
      stack.push_back({c, depth + 1});
    }
  }
  EXPECT_EQ(covered, bvh.triangles.size());
  EXPECT_EQ(maxDepth, bvh.stats.maxDepth);
  EXPECT_LT(bvh.stats.maxDepth, 64u);
}

// The 4-wide nodes the traversal walks: every slot of `triangles` is in exactly one leaf, so
// each reference is reachable exactly once; every node is some node's child exactly once;
// children's boxes lie inside their parents' and the stack bound holds.
void checkWideTree(const Bvh& bvh) {
  ASSERT_FALSE(bvh.nodes.empty());
  EXPECT_EQ(bvh.nodes.size(), bvh.stats.wideNodeCount);
  EXPECT_LE(bvh.stats.maxStackEntries, kBvhStackSize);
  std::vector<int> slot(bvh.triangles.size(), 0), parents(bvh.nodes.size(), 0);
  struct Item {
    uint32_t node;
    glm::vec3 lo, hi;
  };
  glm::vec3 inf(std::numeric_limits<float>::infinity());
  std::vector<Item> stack{{0, -inf, inf}};
  while (!stack.empty()) {
    Item item = stack.back();
    stack.pop_back();
    const BvhNode& n = bvh.nodes.at(item.node);
    EXPECT_TRUE(n.hasChild(0)) << "node " << item.node;
    for (uint32_t i = 0; i < kBvhWidth; ++i) {
      if (!n.hasChild(i)) continue;
      glm::vec3 lo = n.childMin(i), hi = n.childMax(i);
      EXPECT_TRUE(glm::all(glm::greaterThanEqual(lo, item.lo)));
      EXPECT_TRUE(glm::all(glm::lessThanEqual(hi, item.hi)));
      if (n.isLeaf(i)) {
        for (uint32_t t = n.index(i); t < n.index(i) + n.leafCount(i); ++t) ++slot.at(t);
      } else {
        ++parents.at(n.index(i));
        stack.push_back({n.index(i), lo, hi});
      }
    }
  }
  EXPECT_TRUE(std::all_of(slot.begin(), slot.end(), [](int k) { return k == 1; }));
  EXPECT_EQ(parents[0], 0);
  EXPECT_TRUE(std::all_of(parents.begin() + 1, parents.end(), [](int k) { return k == 1; }));
}

// `split`: spatial splits or presplitting were on, so triangles may be in several leaves.
void checkStructure(const Bvh& bvh, size_t triangleCount, uint32_t maxLeaf, bool split = true) {
  checkBinaryTree(bvh, triangleCount, maxLeaf, split);
  checkWideTree(bvh);
}

void expectSameHit(const std::optional<Hit>& bvhHit, const std::optional<Hit>& brute,
                   const Ray& ray, size_t rayIndex) {
  ASSERT_EQ(bvhHit.has_value(), brute.has_value()) << "ray " << rayIndex;
  if (!brute) return;
  if (bvhHit->triangleIndex == brute->triangleIndex) {
    // Same routine, same floats: bit-identical.
    EXPECT_EQ(bvhHit->t, brute->t) << "ray " << rayIndex;
    EXPECT_EQ(bvhHit->barycentrics, brute->barycentrics) << "ray " << rayIndex;
  } else {
    // A tie (shared edge or coplanar overlap): both must be at the same distance.
    EXPECT_NEAR(bvhHit->t, brute->t, 1e-5f * std::max(1.0f, brute->t) * glm::length(ray.direction))
        << "ray " << rayIndex;
  }
}

struct RealSceneCase {
  const char* path;
  size_t rays;
  // A generous bound, since tests share the cores; the bench reports the real figure (Sponza's
  // goal is < 1 s on a quiet machine). The sliver room builds 6.8x its triangle count.
  double maxBuildSeconds = 2.0;
};

class RealSceneBvh : public ::testing::TestWithParam<RealSceneCase> {};

TEST_P(RealSceneBvh, ClosestAndAnyHitMatchBruteForce) {
  GG_REQUIRE_SCENE(path, GetParam().path);
  LoadOptions options;
  options.loadTextures = false;
  Scene scene = loadScene(path, options);

  Bvh bvh = buildBvh(scene);
  // Best of three: the first build also pays for page faults of fresh allocations.
  double best = bvh.stats.buildSeconds;
  for (int i = 0; i < 2; ++i) best = std::min(best, buildBvh(scene).stats.buildSeconds);
  std::printf(
      "[ BVH      ] %s: %zu triangles, %u references (%u spatial splits), %u binary nodes, "
      "%u leaves, depth %u, SAH %.2f, %u wide nodes, stack %u, build %.2f ms (best of 3), "
      "%.2f MiB nodes + %.2f MiB triangles\n",
      GetParam().path, scene.triangleCount(), bvh.stats.referenceCount, bvh.stats.spatialSplitCount,
      bvh.stats.nodeCount, bvh.stats.leafCount, bvh.stats.maxDepth, bvh.stats.sahCost,
      bvh.stats.wideNodeCount, bvh.stats.maxStackEntries, best * 1e3, bvh.nodeBytes() / 1048576.0,
      bvh.triangleBytes() / 1048576.0);
#ifdef NDEBUG
  EXPECT_LT(best, GetParam().maxBuildSeconds);
#endif
  checkStructure(bvh, scene.triangleCount(), BvhBuildOptions{}.maxLeafTriangles);

  std::vector<Ray> rays = randomRays(scene, GetParam().rays, 1234);
  size_t hits = 0;
  for (size_t i = 0; i < rays.size(); ++i) {
    std::optional<Hit> brute = bruteForceClosest(scene, rays[i]);
    expectSameHit(intersectClosest(bvh, rays[i]), brute, rays[i], i);
    hits += brute.has_value();

    // Occlusion: shortly before and after the closest hit (or up to infinity).
    Ray shadow = rays[i];
    shadow.tMax = brute ? brute->t * (i % 2 ? 0.999f : 1.001f) : shadow.tMax;
    EXPECT_EQ(intersectAny(bvh, shadow), bruteForceAny(scene, shadow)) << "ray " << i;
  }
  // Half the rays aim at triangles, so most of those must hit.
  EXPECT_GT(hits, rays.size() / 3);
}

INSTANTIATE_TEST_SUITE_P(Scenes, RealSceneBvh,
                         ::testing::Values(RealSceneCase{"cornell-box/cornell-box.gltf", 5000},
                                           RealSceneCase{"shaderball/shaderball.glb", 2000},
                                           RealSceneCase{"sponza/sponza.glb", 600},
                                           RealSceneCase{"sliver-room/sliver-room.gltf", 600, 6.0}),
                         [](const auto& info) {
                           std::string name = info.param.path;
                           return name.substr(0, name.find_first_of("-/"));
                         });

TEST(Bvh, EmptyInputGivesEmptyBvh) {
  Bvh bvh = buildBvh(std::span<const glm::vec3>{}, std::span<const uint32_t>{});
  EXPECT_TRUE(bvh.empty());
  EXPECT_FALSE(intersectClosest(bvh, Ray{}));
  EXPECT_FALSE(intersectAny(bvh, Ray{}));
}

TEST(Bvh, SingleTriangleRootLeafAndBarycentrics) {
  std::vector<glm::vec3> p = {{0, 0, 0}, {1, 0, 0}, {0, 1, 0}};
  std::vector<uint32_t> idx = {0, 1, 2};
  Bvh bvh = buildBvh(p, idx);
  ASSERT_EQ(bvh.binaryNodes.size(), 1u);
  EXPECT_TRUE(bvh.binaryNodes[0].isLeaf());
  ASSERT_EQ(bvh.nodes.size(), 1u);  // a wide root whose only child is the leaf
  EXPECT_TRUE(bvh.nodes[0].isLeaf(0));
  EXPECT_FALSE(bvh.nodes[0].hasChild(1));
  Ray ray{{0.25f, 0.5f, 1.0f}, {0, 0, -1}};
  auto hit = intersectClosest(bvh, ray);
  ASSERT_TRUE(hit);
  EXPECT_FLOAT_EQ(hit->t, 1.0f);
  EXPECT_FLOAT_EQ(hit->barycentrics.x, 0.25f);  // weight of v1
  EXPECT_FLOAT_EQ(hit->barycentrics.y, 0.5f);   // weight of v2
  ray.tMax = 0.5f;
  EXPECT_FALSE(intersectAny(bvh, ray));
  ray.tMax = 1.5f;
  EXPECT_TRUE(intersectAny(bvh, ray));
}

TEST(Bvh, IdenticalTrianglesStillGiveSmallLeaves) {
  // SAH cannot separate identical centroids; the median fallback must keep leaves small.
  std::vector<glm::vec3> p = {{0, 0, 0}, {1, 0, 0}, {0, 1, 0}};
  std::vector<uint32_t> idx;
  for (int i = 0; i < 1000; ++i) idx.insert(idx.end(), {0, 1, 2});
  Bvh bvh = buildBvh(p, idx);
  checkStructure(bvh, 1000, 4);
  auto hit = intersectClosest(bvh, Ray{{0.2f, 0.2f, 1.0f}, {0, 0, -1}});
  ASSERT_TRUE(hit);
  EXPECT_FLOAT_EQ(hit->t, 1.0f);
}

TEST(Bvh, DepthLimitIsHonoured) {
  // A geometric sequence of triangle sizes makes SAH build a very deep, list-like tree.
  std::vector<glm::vec3> p;
  std::vector<uint32_t> idx;
  for (int i = 0; i < 2000; ++i) {
    float s = std::pow(1.01f, float(i));
    auto base = static_cast<uint32_t>(p.size());
    p.insert(p.end(), {{s, 0, 0}, {s, 0.001f, 0}, {s, 0, 0.001f}});
    idx.insert(idx.end(), {base, base + 1, base + 2});
  }
  BvhBuildOptions options;
  options.maxDepth = 12;
  Bvh bvh = buildBvh(p, idx, options);
  EXPECT_LE(bvh.stats.maxDepth, 12u);
  checkStructure(bvh, 2000, 4);
}

TEST(Bvh, RejectsBadInput) {
  std::vector<glm::vec3> p = {{0, 0, 0}, {1, 0, 0}, {0, 1, 0}};
  std::vector<uint32_t> bad = {0, 1, 3};
  EXPECT_THROW(buildBvh(p, bad), Error);
  std::vector<uint32_t> notTriangles = {0, 1};
  EXPECT_THROW(buildBvh(p, notTriangles), Error);
  BvhBuildOptions options;
  options.binCount = 1;
  std::vector<uint32_t> ok = {0, 1, 2};
  EXPECT_THROW(buildBvh(p, ok, options), Error);
  options = {};
  options.maxLeafTriangles = 16;  // more than a 4-bit leaf count holds
  EXPECT_THROW(buildBvh(p, ok, options), Error);
  options = {};
  options.spatialBinCount = 65;
  EXPECT_THROW(buildBvh(p, ok, options), Error);
}

// The compressed node traversal reads holds each child's exact box, rounded outwards by less
// than one step per side, and a step is at most 2 / 255 of the node's extent on its axis
// (exact where the extent is 0: the flat box around an axis-aligned wall keeps its plane).
void checkCompressedBoxes(const BvhNode& node) {
  BvhCompressedNode c = BvhCompressedNode::compress(node);
  EXPECT_EQ(c.child, node.child);
  glm::vec3 lower(INFINITY), upper(-INFINITY);
  for (uint32_t i = 0; i < kBvhWidth; ++i) {
    if (!node.hasChild(i)) continue;
    lower = glm::min(lower, node.childMin(i));
    upper = glm::max(upper, node.childMax(i));
  }
  glm::vec3 step = c.step();
  for (uint32_t i = 0; i < kBvhWidth; ++i) {
    if (!node.hasChild(i)) continue;
    for (int a = 0; a < 3; ++a) {
      SCOPED_TRACE("child " + std::to_string(i) + ", axis " + std::to_string(a));
      ASSERT_LE(c.childMin(i)[a], node.childMin(i)[a]);
      ASSERT_GE(c.childMax(i)[a], node.childMax(i)[a]);
      EXPECT_LT(node.childMin(i)[a] - c.childMin(i)[a], step[a] * 1.001f);
      EXPECT_LT(c.childMax(i)[a] - node.childMax(i)[a], step[a] * 1.001f);
      float extent = upper[a] - lower[a];
      if (extent == 0.0f) {
        EXPECT_EQ(c.childMin(i)[a], node.childMin(i)[a]);
        EXPECT_EQ(c.childMax(i)[a], node.childMax(i)[a]);
      } else {
        EXPECT_LE(step[a], extent * 2.0f / 255.0f);
      }
    }
  }
}

TEST(Bvh, CompressedNodesHoldTheExactBoxes) {
  std::mt19937 rng(7);
  std::uniform_real_distribution<float> u(-1.0f, 1.0f);
  for (int n = 0; n < 2000; ++n) {
    BvhNode node;
    // Boxes at every scale, far from the origin and near it, some flat, some children empty.
    float scale = std::ldexp(1.0f, int(n % 40) - 20), offset = 1000.0f * u(rng);
    for (uint32_t i = 0; i < kBvhWidth; ++i) {
      if (n % 7 == 0 && i == 3) continue;
      glm::vec3 a = glm::vec3(offset) + scale * glm::vec3(u(rng), u(rng), u(rng));
      glm::vec3 b = glm::vec3(offset) + scale * glm::vec3(u(rng), u(rng), u(rng));
      if (n % 5 == 0) b.y = a.y;  // a flat wall
      glm::vec3 lo = glm::min(a, b), hi = glm::max(a, b);
      node.minX[i] = lo.x, node.minY[i] = lo.y, node.minZ[i] = lo.z;
      node.maxX[i] = hi.x, node.maxY[i] = hi.y, node.maxZ[i] = hi.z;
      node.child[i] = i + 1;
    }
    if (n % 5 == 0) {  // the wall's plane shared by all children: zero extent on y
      for (uint32_t i = 0; i < kBvhWidth; ++i) node.minY[i] = node.maxY[i] = offset;
    }
    checkCompressedBoxes(node);
    if (HasFatalFailure()) return;
  }
  // And every node of a real tree.
  GG_REQUIRE_SCENE(path, "shaderball/shaderball.glb");
  LoadOptions options;
  options.loadTextures = false;
  Bvh bvh = buildBvh(loadScene(path, options));
  ASSERT_EQ(bvh.compressedNodes.size(), bvh.nodes.size());
  for (const BvhNode& node : bvh.nodes) {
    checkCompressedBoxes(node);
    if (HasFatalFailure()) return;
  }
}

TEST(Bvh, LayoutIsStd430Compatible) {
  EXPECT_EQ(sizeof(BvhCompressedNode), 64u);
  EXPECT_EQ(offsetof(BvhCompressedNode, scaleExponents), 12u);
  EXPECT_EQ(offsetof(BvhCompressedNode, child), 16u);
  EXPECT_EQ(offsetof(BvhCompressedNode, quantizedXY), 32u);
  EXPECT_EQ(offsetof(BvhCompressedNode, quantizedZ), 48u);
  EXPECT_EQ(sizeof(BvhNode), 112u);
  EXPECT_EQ(offsetof(BvhNode, maxX), 16u);
  EXPECT_EQ(offsetof(BvhNode, minY), 32u);
  EXPECT_EQ(offsetof(BvhNode, maxZ), 80u);
  EXPECT_EQ(offsetof(BvhNode, child), 96u);
  EXPECT_EQ(sizeof(BvhTriangle), 48u);
  EXPECT_EQ(offsetof(BvhTriangle, triangleIndex), 12u);
  EXPECT_EQ(offsetof(BvhTriangle, v1), 16u);
  EXPECT_EQ(offsetof(BvhTriangle, v2), 32u);
  EXPECT_EQ(sizeof(Vertex), 48u);
  EXPECT_EQ(offsetof(Vertex, normal), 16u);
  EXPECT_EQ(offsetof(Vertex, tangent), 32u);
}

// Spatial splits on long thin diagonal triangles: a tree of lower SAH cost than object splits
// alone, within the duplication budget, and the same hits as brute force.
TEST(Bvh, SpatialSplitsBeatObjectSplitsOnSlivers) {
  TestMesh mesh = sliverMesh(3000, 7);
  Scene scene = sceneOf(mesh);
  BvhBuildOptions objectOnly;  // the builder before spatial splits and presplitting
  objectOnly.spatialSplits = false;
  objectOnly.presplitBudget = 0.0f;
  Bvh plain = buildBvh(mesh.positions, mesh.indices, objectOnly);
  Bvh split = buildBvh(mesh.positions, mesh.indices);
  std::printf(
      "[ BVH      ] 3000 slivers: SAH %.2f object splits, %.2f with presplitting and "
      "%u spatial splits (%u references)\n",
      plain.stats.sahCost, split.stats.sahCost, split.stats.spatialSplitCount,
      split.stats.referenceCount);
  checkStructure(plain, 3000, 4, false);
  checkStructure(split, 3000, 4, true);
  EXPECT_GT(split.stats.spatialSplitCount, 0u);
  EXPECT_LT(split.stats.sahCost, 0.8f * plain.stats.sahCost);
  BvhBuildOptions defaults;
  EXPECT_LE(split.stats.referenceCount,
            3000.0 * (1.0 + defaults.presplitBudget) * (1.0 + defaults.duplicationBudget));
  std::vector<Ray> rays = randomRays(scene, 3000, 99);
  for (size_t i = 0; i < rays.size(); ++i) {
    std::optional<Hit> brute = bruteForceClosest(scene, rays[i]);
    expectSameHit(intersectClosest(split, rays[i]), brute, rays[i], i);
    Ray shadow = rays[i];
    shadow.tMax = brute ? brute->t * (i % 2 ? 0.999f : 1.001f) : shadow.tMax;
    EXPECT_EQ(intersectAny(split, shadow), bruteForceAny(scene, shadow)) << "ray " << i;
  }
}

// Rays from inside a closed mesh through its vertices (where up to 96 slivers meet) and along
// its edges always hit it: the watertight triangle test leaves no cracks.
TEST(Bvh, RaysThroughSharedVerticesAndEdgesNeverSlipThrough) {
  glm::vec3 centre(0.3f, -0.2f, 0.1f);
  TestMesh mesh = sliverSphere(centre, 1.0f, 96, 5);
  Bvh bvh = buildBvh(mesh.positions, mesh.indices);
  checkStructure(bvh, mesh.indices.size() / 3, 4);
  std::mt19937 rng(3);
  std::uniform_real_distribution<float> u01(0.0f, 1.0f);
  size_t rays = 0;
  for (size_t t = 0; t < mesh.indices.size() / 3; ++t) {
    for (int corner = 0; corner < 3; ++corner) {
      glm::vec3 a = mesh.positions[mesh.indices[3 * t + corner]];
      glm::vec3 b = mesh.positions[mesh.indices[3 * t + (corner + 1) % 3]];
      // From near the centre through the vertex, and through a point of the edge.
      glm::vec3 origin = centre + 0.01f * glm::vec3(u01(rng), u01(rng), u01(rng));
      for (glm::vec3 target : {a, glm::mix(a, b, u01(rng))}) {
        Ray ray{origin, target - origin};
        ++rays;
        ASSERT_TRUE(intersectClosest(bvh, ray)) << "triangle " << t << " corner " << corner;
        ASSERT_TRUE(intersectAny(bvh, ray)) << "triangle " << t << " corner " << corner;
      }
    }
  }
  EXPECT_GT(rays, 1000u);
}

TEST(Bvh, WatertightTestHitsBothTrianglesOfAnEdgeExactlyOnIt) {
  // Two triangles sharing the diagonal of the unit square, a ray straight down the diagonal.
  BvhTriangle lower{{0, 0, 0}, 0, {1, 0, 0}, 0, {1, 1, 0}, 0};
  BvhTriangle upper{{0, 0, 0}, 1, {1, 1, 0}, 0, {0, 1, 0}, 0};
  for (float s : {0.25f, 0.5f, 0.75f}) {
    Ray ray{{s, s, 1.0f}, {0, 0, -1}};
    auto a = intersectTriangle(ray, lower), b = intersectTriangle(ray, upper);
    ASSERT_TRUE(a && b) << s;
    EXPECT_FLOAT_EQ(a->t, 1.0f);
    EXPECT_EQ(a->t, b->t);
  }
  // Grazing: a ray in the triangle's plane never hits.
  EXPECT_FALSE(intersectTriangle(Ray{{-1, 0.5f, 0}, {1, 0, 0}}, lower));
}

}  // namespace
}  // namespace guidegraph::test
