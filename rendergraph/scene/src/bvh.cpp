// Binned SAH BVH construction and the CPU reference traversal.
//
// The builder works top-down on an index array that it partitions in place, so every node's
// triangles are a contiguous range and leaves need no extra indirection. Each split considers
// `binCount` candidate planes per axis placed uniformly over the centroid bounds (Wald 2007);
// all three axes are binned in one pass over the triangles.

#include "guidegraph/bvh.h"

#include <algorithm>
#include <array>
#include <chrono>
#include <cmath>
#include <string>

#include "guidegraph/scene.h"

namespace guidegraph {
namespace {

constexpr uint32_t kMaxBins = 64;
constexpr uint32_t kTraversalStackSize = 64;

// Per-triangle data the builder needs, precomputed once.
struct BuildTriangles {
  std::vector<glm::vec3> boundsMin;
  std::vector<glm::vec3> boundsMax;
  std::vector<glm::vec3> centroids;
};

struct Bin {
  Bounds3 bounds;
  uint32_t count = 0;
};

struct Split {
  int axis = -1;     // -1: no useful SAH split exists
  uint32_t bin = 0;  // triangles in bins [0, bin] go left
  float cost = std::numeric_limits<float>::infinity();
};

struct BuildTask {
  uint32_t node;
  uint32_t begin;
  uint32_t end;
  uint32_t depth;
};

float halfArea(const Bounds3& b) {
  if (b.empty()) return 0.0f;
  glm::vec3 d = b.diagonal();
  return d.x * d.y + d.y * d.z + d.z * d.x;
}

Bounds3 merge(const Bounds3& a, const Bounds3& b) {
  Bounds3 r;
  r.min = glm::min(a.min, b.min);
  r.max = glm::max(a.max, b.max);
  return r;
}

// Number of halvings needed to get from `count` triangles down to leaves of `maxLeaf`.
uint32_t levelsToLeaves(uint32_t count, uint32_t maxLeaf) {
  uint32_t levels = 0;
  for (uint64_t capacity = maxLeaf; capacity < count; capacity *= 2) ++levels;
  return levels;
}

// Maps a centroid coordinate to its bin; must be identical in binning and partitioning.
uint32_t binOf(float c, float cmin, float scale, uint32_t binCount) {
  auto b = static_cast<int64_t>((c - cmin) * scale);
  return static_cast<uint32_t>(std::clamp<int64_t>(b, 0, binCount - 1));
}

void validate(std::span<const glm::vec3> positions, std::span<const uint32_t> indices,
              const BvhBuildOptions& options) {
  if (indices.size() % 3 != 0)
    throw Error("buildBvh: index count " + std::to_string(indices.size()) +
                " is not a multiple of 3");
  if (indices.size() / 3 > BvhNode::kCountMask)
    throw Error("buildBvh: too many triangles for 30-bit node counts");
  for (size_t i = 0; i < indices.size(); ++i) {
    if (indices[i] >= positions.size())
      throw Error("buildBvh: index " + std::to_string(i) + " = " + std::to_string(indices[i]) +
                  " is out of range (" + std::to_string(positions.size()) + " positions)");
  }
  if (options.binCount < 2 || options.binCount > kMaxBins)
    throw Error("buildBvh: binCount must be in [2, 64]");
  if (options.maxLeafTriangles < 1 || options.maxLeafTriangles > BvhNode::kCountMask)
    throw Error("buildBvh: maxLeafTriangles must be at least 1");
  if (options.maxDepth < 1 || options.maxDepth >= kTraversalStackSize)
    throw Error("buildBvh: maxDepth must be in [1, 63]");
  uint32_t needed =
      levelsToLeaves(static_cast<uint32_t>(indices.size() / 3), options.maxLeafTriangles);
  if (needed > options.maxDepth)
    throw Error("buildBvh: maxDepth " + std::to_string(options.maxDepth) + " is too small for " +
                std::to_string(indices.size() / 3) + " triangles (needs " + std::to_string(needed) +
                ")");
}

BuildTriangles prepareTriangles(std::span<const glm::vec3> positions,
                                std::span<const uint32_t> indices) {
  size_t n = indices.size() / 3;
  BuildTriangles t;
  t.boundsMin.resize(n);
  t.boundsMax.resize(n);
  t.centroids.resize(n);
  for (size_t i = 0; i < n; ++i) {
    const glm::vec3& a = positions[indices[3 * i]];
    const glm::vec3& b = positions[indices[3 * i + 1]];
    const glm::vec3& c = positions[indices[3 * i + 2]];
    t.boundsMin[i] = glm::min(a, glm::min(b, c));
    t.boundsMax[i] = glm::max(a, glm::max(b, c));
    // The bounds centre, not the vertex mean: it splits long thin triangles more evenly.
    t.centroids[i] = 0.5f * (t.boundsMin[i] + t.boundsMax[i]);
  }
  return t;
}

class Builder {
 public:
  Builder(const BuildTriangles& tris, const BvhBuildOptions& options)
      : tris_(tris), options_(options) {}

  void build(std::vector<uint32_t>& order, std::vector<BvhNode>& nodes, BvhBuildStats& stats) {
    uint32_t n = static_cast<uint32_t>(order.size());
    // A binary tree with leaves of >= 1 triangle has at most 2n - 1 nodes.
    nodes.clear();
    nodes.reserve(2 * static_cast<size_t>(n));
    nodes.emplace_back();
    std::vector<BuildTask> tasks{{0, 0, n, 0}};
    while (!tasks.empty()) {
      BuildTask task = tasks.back();
      tasks.pop_back();
      buildNode(task, order, nodes, stats, tasks);
    }
    nodes.shrink_to_fit();
    stats.nodeCount = static_cast<uint32_t>(nodes.size());
  }

 private:
  void buildNode(const BuildTask& task, std::vector<uint32_t>& order, std::vector<BvhNode>& nodes,
                 BvhBuildStats& stats, std::vector<BuildTask>& tasks) {
    Bounds3 bounds, centroidBounds;
    for (uint32_t i = task.begin; i < task.end; ++i) {
      uint32_t t = order[i];
      bounds.min = glm::min(bounds.min, tris_.boundsMin[t]);
      bounds.max = glm::max(bounds.max, tris_.boundsMax[t]);
      centroidBounds.extend(tris_.centroids[t]);
    }
    nodes[task.node].boundsMin = bounds.min;
    nodes[task.node].boundsMax = bounds.max;
    stats.maxDepth = std::max(stats.maxDepth, task.depth);

    uint32_t count = task.end - task.begin;
    uint32_t mid = 0;
    int axis = -1;
    bool mustSplit = count > options_.maxLeafTriangles;
    // Close to the depth limit, only balanced splits still guarantee reaching small leaves.
    bool balanced =
        task.depth + 1 + levelsToLeaves(count, options_.maxLeafTriangles) > options_.maxDepth;
    if (count > 1 && !balanced) {
      Split split = findSahSplit(task, order, centroidBounds, halfArea(bounds));
      float leafCost = options_.intersectionCost * static_cast<float>(count);
      if (split.axis >= 0 && (mustSplit || split.cost < leafCost)) {
        axis = split.axis;
        mid = partitionByBin(task, order, centroidBounds, split);
      }
    }
    if (axis < 0 && mustSplit) {
      axis = largestAxis(centroidBounds);
      mid = partitionAtMedian(task, order, axis);
    }

    if (axis < 0) {
      nodes[task.node].leftOrFirst = task.begin;
      nodes[task.node].countAndAxis = count;
      ++stats.leafCount;
      return;
    }
    auto left = static_cast<uint32_t>(nodes.size());
    nodes.emplace_back();
    nodes.emplace_back();
    nodes[task.node].leftOrFirst = left;
    nodes[task.node].countAndAxis = static_cast<uint32_t>(axis) << BvhNode::kAxisShift;
    // Right first so the left subtree is built (and laid out) next: better memory locality.
    tasks.push_back({left + 1, mid, task.end, task.depth + 1});
    tasks.push_back({left, task.begin, mid, task.depth + 1});
  }

  Split findSahSplit(const BuildTask& task, const std::vector<uint32_t>& order,
                     const Bounds3& centroidBounds, float nodeArea) const {
    const uint32_t binCount = options_.binCount;
    std::array<std::array<Bin, kMaxBins>, 3> bins{};
    glm::vec3 extent = centroidBounds.diagonal();
    glm::vec3 scale;
    for (int a = 0; a < 3; ++a)
      scale[a] = extent[a] > 0.0f ? static_cast<float>(binCount) / extent[a] : 0.0f;

    for (uint32_t i = task.begin; i < task.end; ++i) {
      uint32_t t = order[i];
      for (int a = 0; a < 3; ++a) {
        if (extent[a] <= 0.0f) continue;
        Bin& bin = bins[a][binOf(tris_.centroids[t][a], centroidBounds.min[a], scale[a], binCount)];
        ++bin.count;
        bin.bounds.min = glm::min(bin.bounds.min, tris_.boundsMin[t]);
        bin.bounds.max = glm::max(bin.bounds.max, tris_.boundsMax[t]);
      }
    }

    Split best;
    if (nodeArea <= 0.0f) return best;  // points or lines: no ray hits them anyway
    for (int a = 0; a < 3; ++a) {
      if (extent[a] <= 0.0f) continue;
      // Sweep from the right to get, for every plane, the cost of everything on its right.
      std::array<float, kMaxBins> rightCost{};
      Bounds3 rightBounds;
      uint32_t rightCount = 0;
      for (uint32_t b = binCount - 1; b > 0; --b) {
        rightBounds = merge(rightBounds, bins[a][b].bounds);
        rightCount += bins[a][b].count;
        rightCost[b - 1] = halfArea(rightBounds) * static_cast<float>(rightCount);
      }
      Bounds3 leftBounds;
      uint32_t leftCount = 0;
      for (uint32_t b = 0; b + 1 < binCount; ++b) {
        leftBounds = merge(leftBounds, bins[a][b].bounds);
        leftCount += bins[a][b].count;
        uint32_t rightN = task.end - task.begin - leftCount;
        if (leftCount == 0 || rightN == 0) continue;
        float cost = options_.traversalCost +
                     options_.intersectionCost *
                         (halfArea(leftBounds) * static_cast<float>(leftCount) + rightCost[b]) /
                         nodeArea;
        if (cost < best.cost) best = {a, b, cost};
      }
    }
    return best;
  }

  uint32_t partitionByBin(const BuildTask& task, std::vector<uint32_t>& order,
                          const Bounds3& centroidBounds, const Split& split) const {
    int a = split.axis;
    float scale = static_cast<float>(options_.binCount) / centroidBounds.diagonal()[a];
    auto first = order.begin() + task.begin;
    auto last = order.begin() + task.end;
    auto midIt = std::partition(first, last, [&](uint32_t t) {
      return binOf(tris_.centroids[t][a], centroidBounds.min[a], scale, options_.binCount) <=
             split.bin;
    });
    return static_cast<uint32_t>(midIt - order.begin());
  }

  // Fallback when SAH cannot separate the triangles (identical centroids) or the depth limit is
  // near: halve the range by centroid order (or arbitrarily, if all centroids coincide).
  uint32_t partitionAtMedian(const BuildTask& task, std::vector<uint32_t>& order, int axis) const {
    uint32_t mid = task.begin + (task.end - task.begin) / 2;
    std::nth_element(order.begin() + task.begin, order.begin() + mid, order.begin() + task.end,
                     [&](uint32_t x, uint32_t y) {
                       return tris_.centroids[x][axis] < tris_.centroids[y][axis];
                     });
    return mid;
  }

  static int largestAxis(const Bounds3& b) {
    glm::vec3 d = b.diagonal();
    if (d.x >= d.y && d.x >= d.z) return 0;
    return d.y >= d.z ? 1 : 2;
  }

  const BuildTriangles& tris_;
  const BvhBuildOptions& options_;
};

float computeSahCost(const std::vector<BvhNode>& nodes, const BvhBuildOptions& options) {
  if (nodes.empty()) return 0.0f;
  auto areaOf = [](const BvhNode& n) { return halfArea(Bounds3{n.boundsMin, n.boundsMax}); };
  float rootArea = areaOf(nodes[0]);
  if (rootArea <= 0.0f) return 0.0f;
  double cost = 0.0;
  for (const BvhNode& n : nodes) {
    double relative = areaOf(n) / rootArea;
    cost += n.isLeaf() ? relative * options.intersectionCost * n.triangleCount()
                       : relative * options.traversalCost;
  }
  return static_cast<float>(cost);
}

// ---------------------------------------------------------------------------------------------
// Traversal

// 1 + 2 * gamma(3), the conservative slab-test factor of pbrt: keeps rounding in the slab
// distances from rejecting boxes that the triangle test would hit (flat boxes of planar walls).
constexpr float kSlabFarScale =
    1.0f + 2.0f * (3.0f * 0.5f * std::numeric_limits<float>::epsilon()) /
               (1.0f - 3.0f * 0.5f * std::numeric_limits<float>::epsilon());

struct PreparedRay {
  glm::vec3 origin;
  glm::vec3 invDirection;
  float tMin;
};

// Entry distance of the ray into the node's box, or +inf when it misses within (tMin, tMax).
float slabEntry(const PreparedRay& ray, const BvhNode& node, float tMax) {
  float tNear = ray.tMin;
  float tFar = tMax;
  for (int a = 0; a < 3; ++a) {
    float t0 = (node.boundsMin[a] - ray.origin[a]) * ray.invDirection[a];
    float t1 = (node.boundsMax[a] - ray.origin[a]) * ray.invDirection[a];
    if (t0 > t1) std::swap(t0, t1);
    t1 *= kSlabFarScale;
    // Written so that NaN (0 * inf for a ray in a slab plane) leaves the interval unchanged.
    tNear = t0 > tNear ? t0 : tNear;
    tFar = t1 < tFar ? t1 : tFar;
  }
  return tNear <= tFar ? tNear : std::numeric_limits<float>::infinity();
}

PreparedRay prepare(const Ray& ray) {
  return {ray.origin, 1.0f / ray.direction, ray.tMin};
}

// Visits leaves front to back; `onLeaf` returns true to stop the traversal.
template <typename LeafFn>
void traverse(const Bvh& bvh, const PreparedRay& pray, const float& tMax, LeafFn&& onLeaf) {
  if (bvh.nodes.empty()) return;
  std::array<uint32_t, kTraversalStackSize> stack;
  uint32_t sp = 0;
  uint32_t nodeIndex = 0;
  if (slabEntry(pray, bvh.nodes[0], tMax) == std::numeric_limits<float>::infinity()) return;
  while (true) {
    const BvhNode& node = bvh.nodes[nodeIndex];
    if (node.isLeaf()) {
      if (onLeaf(node)) return;
      if (sp == 0) return;
      nodeIndex = stack[--sp];
      continue;
    }
    uint32_t nearChild = node.leftOrFirst;
    uint32_t farChild = nearChild + 1;
    float tNearChild = slabEntry(pray, bvh.nodes[nearChild], tMax);
    float tFarChild = slabEntry(pray, bvh.nodes[farChild], tMax);
    if (tFarChild < tNearChild) {
      std::swap(nearChild, farChild);
      std::swap(tNearChild, tFarChild);
    }
    constexpr float kMiss = std::numeric_limits<float>::infinity();
    if (tNearChild == kMiss) {
      if (sp == 0) return;
      nodeIndex = stack[--sp];
      continue;
    }
    nodeIndex = nearChild;
    if (tFarChild != kMiss) stack[sp++] = farChild;
  }
}

}  // namespace

Bvh buildBvh(std::span<const glm::vec3> positions, std::span<const uint32_t> indices,
             const BvhBuildOptions& options) {
  validate(positions, indices, options);
  auto start = std::chrono::steady_clock::now();
  Bvh bvh;
  size_t n = indices.size() / 3;
  if (n == 0) return bvh;

  BuildTriangles tris = prepareTriangles(positions, indices);
  std::vector<uint32_t> order(n);
  for (uint32_t i = 0; i < n; ++i) order[i] = i;
  Builder(tris, options).build(order, bvh.nodes, bvh.stats);

  bvh.triangles.resize(n);
  for (size_t i = 0; i < n; ++i) {
    uint32_t t = order[i];
    BvhTriangle& out = bvh.triangles[i];
    out.v0 = positions[indices[3 * t]];
    out.v1 = positions[indices[3 * t + 1]];
    out.v2 = positions[indices[3 * t + 2]];
    out.triangleIndex = t;
  }
  bvh.stats.sahCost = computeSahCost(bvh.nodes, options);
  bvh.stats.buildSeconds =
      std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  return bvh;
}

Bvh buildBvh(const Scene& scene, const BvhBuildOptions& options) {
  std::vector<glm::vec3> positions(scene.vertices.size());
  for (size_t i = 0; i < positions.size(); ++i) positions[i] = scene.vertices[i].position;
  return buildBvh(positions, scene.indices, options);
}

std::optional<Hit> intersectTriangle(const Ray& ray, const BvhTriangle& tri) {
  glm::vec3 e1 = tri.v1 - tri.v0;
  glm::vec3 e2 = tri.v2 - tri.v0;
  glm::vec3 p = glm::cross(ray.direction, e2);
  float det = glm::dot(e1, p);
  // Parallel rays and degenerate triangles never hit (this also rejects NaN determinants).
  if (!(std::abs(det) > 0.0f)) return std::nullopt;
  float invDet = 1.0f / det;
  glm::vec3 s = ray.origin - tri.v0;
  float b1 = glm::dot(s, p) * invDet;
  if (b1 < 0.0f || b1 > 1.0f) return std::nullopt;
  glm::vec3 q = glm::cross(s, e1);
  float b2 = glm::dot(ray.direction, q) * invDet;
  if (b2 < 0.0f || b1 + b2 > 1.0f) return std::nullopt;
  float t = glm::dot(e2, q) * invDet;
  if (!(t > ray.tMin && t < ray.tMax)) return std::nullopt;
  return Hit{t, {b1, b2}, tri.triangleIndex};
}

std::optional<Hit> intersectClosest(const Bvh& bvh, const Ray& ray) {
  Ray current = ray;
  std::optional<Hit> closest;
  PreparedRay pray = prepare(ray);
  traverse(bvh, pray, current.tMax, [&](const BvhNode& leaf) {
    uint32_t end = leaf.leftOrFirst + leaf.triangleCount();
    for (uint32_t i = leaf.leftOrFirst; i < end; ++i) {
      if (auto hit = intersectTriangle(current, bvh.triangles[i])) {
        closest = hit;
        current.tMax = hit->t;
      }
    }
    return false;
  });
  return closest;
}

bool intersectAny(const Bvh& bvh, const Ray& ray) {
  bool occluded = false;
  traverse(bvh, prepare(ray), ray.tMax, [&](const BvhNode& leaf) {
    uint32_t end = leaf.leftOrFirst + leaf.triangleCount();
    for (uint32_t i = leaf.leftOrFirst; i < end; ++i) {
      if (intersectTriangle(ray, bvh.triangles[i])) {
        occluded = true;
        return true;
      }
    }
    return false;
  });
  return occluded;
}

}  // namespace guidegraph
