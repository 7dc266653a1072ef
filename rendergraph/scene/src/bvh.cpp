// BVH construction (binned SAH with spatial splits), the collapse into 4-wide nodes, and the
// CPU reference traversal that passes/common/scene_bvh.glsl mirrors.
//
// The builder works top-down on triangle references: a triangle, and the box of the part of
// it that a node holds. Each node considers `binCount` object-split planes per axis over the
// reference centroids (Wald 2007) and, where the two sides of the best one would overlap,
// `spatialBinCount` spatial-split planes per axis over the node's box whose bins hold the
// pieces of the triangles clipped to them (Stich, Friedrich, Dietrich 2009). A reference cut
// by a chosen spatial plane goes to one side whole when that is cheaper ("unsplitting"), and
// is otherwise clipped into both.

#include "guidegraph/bvh.h"

#include <algorithm>
#include <array>
#include <bit>
#include <chrono>
#include <cmath>
#include <string>
#include <thread>

#include "guidegraph/scene.h"

namespace guidegraph {
namespace {

constexpr uint32_t kMaxBins = 64;
// Builds of fewer references stay on one thread (a thread costs more than they take).
constexpr size_t kParallelBuildReferences = 20000;
// What 28-bit leaf entries can address (a leaf of 15 must not read as kBvhEmptyChild).
constexpr uint64_t kMaxReferences = kBvhIndexMask - kBvhMaxLeafTriangles;
// Presplitting adds at most this many references, whatever the budget: memory stays bounded
// on very large scenes (4M x 48 bytes of BvhTriangle).
constexpr uint64_t kMaxPresplitPieces = uint64_t(1) << 22;
constexpr float kInf = std::numeric_limits<float>::infinity();

struct Reference {
  Bounds3 bounds;  // of the part of the triangle this reference stands for
  uint32_t triangle = 0;
  glm::vec3 centroid() const { return bounds.center(); }
};

struct Bin {
  Bounds3 bounds;
  uint32_t count = 0;
};

struct ObjectSplit {
  int axis = -1;     // -1: no useful split exists
  uint32_t bin = 0;  // references in bins [0, bin] go left
  float cost = kInf;
  Bounds3 left, right;
};

struct SpatialSplit {
  int axis = -1;
  float plane = 0.0f;
  float cost = kInf;
  Bounds3 left, right;
  uint32_t leftCount = 0, rightCount = 0;
};

struct BuildTask {
  uint32_t node;
  uint32_t depth;
  std::vector<Reference> refs;
  uint64_t budget;  // duplicates spatial splits may still add in this subtree
};

float halfArea(const Bounds3& b) {
  if (b.empty()) return 0.0f;
  glm::vec3 d = b.diagonal();
  return d.x * d.y + d.y * d.z + d.z * d.x;
}

Bounds3 merge(const Bounds3& a, const Bounds3& b) {
  return {glm::min(a.min, b.min), glm::max(a.max, b.max)};
}

Bounds3 intersection(const Bounds3& a, const Bounds3& b) {
  return {glm::max(a.min, b.min), glm::min(a.max, b.max)};
}

// Number of halvings needed to get from `count` triangles down to leaves of `maxLeaf`.
uint32_t levelsToLeaves(uint64_t count, uint32_t maxLeaf) {
  uint32_t levels = 0;
  for (uint64_t capacity = maxLeaf; capacity < count; capacity *= 2) ++levels;
  return levels;
}

// Maps a coordinate to its bin; must be identical in binning and partitioning.
uint32_t binOf(float c, float cmin, float scale, uint32_t binCount) {
  auto b = static_cast<int64_t>((c - cmin) * scale);
  return static_cast<uint32_t>(std::clamp<int64_t>(b, 0, binCount - 1));
}

void validate(std::span<const glm::vec3> positions, std::span<const uint32_t> indices,
              const BvhBuildOptions& options) {
  if (indices.size() % 3 != 0)
    throw Error("buildBvh: index count " + std::to_string(indices.size()) +
                " is not a multiple of 3");
  // Leaves address their first triangle with 28 bits; the budgets shrink to stay within them.
  if (indices.size() / 3 > kMaxReferences)
    throw Error("buildBvh: too many triangles for 28-bit node entries");
  for (size_t i = 0; i < indices.size(); ++i) {
    if (indices[i] >= positions.size())
      throw Error("buildBvh: index " + std::to_string(i) + " = " + std::to_string(indices[i]) +
                  " is out of range (" + std::to_string(positions.size()) + " positions)");
  }
  if (options.binCount < 2 || options.binCount > kMaxBins)
    throw Error("buildBvh: binCount must be in [2, 64]");
  if (options.spatialBinCount < 2 || options.spatialBinCount > kMaxBins)
    throw Error("buildBvh: spatialBinCount must be in [2, 64]");
  if (options.maxLeafTriangles < 1 || options.maxLeafTriangles > kBvhMaxLeafTriangles)
    throw Error("buildBvh: maxLeafTriangles must be in [1, 15]");
  if (!(options.duplicationBudget >= 0.0f) || !(options.spatialSplitAlpha >= 0.0f) ||
      !(options.presplitBudget >= 0.0f))
    throw Error("buildBvh: duplicationBudget, presplitBudget and spatialSplitAlpha must be >= 0");
  if (options.maxDepth < 1 || options.maxDepth >= 64)
    throw Error("buildBvh: maxDepth must be in [1, 63]");
  uint32_t needed = levelsToLeaves(indices.size() / 3, options.maxLeafTriangles);
  if (needed > options.maxDepth)
    throw Error("buildBvh: maxDepth " + std::to_string(options.maxDepth) + " is too small for " +
                std::to_string(indices.size() / 3) + " triangles (needs " + std::to_string(needed) +
                ")");
}

// Rounding in the clipped vertices must never make a piece's box smaller than the piece:
// a few ulps of the coordinates' magnitude outwards, never beyond the reference's own box.
Bounds3 padded(const Bounds3& b, const Bounds3& limit, int exactAxis) {
  Bounds3 r = b;
  for (int a = 0; a < 3; ++a) {
    if (a == exactAxis) continue;
    float m = std::max(std::abs(limit.min[a]), std::abs(limit.max[a]));
    float pad = m * 8.0f * std::numeric_limits<float>::epsilon();
    r.min[a] = std::max(r.min[a] - pad, limit.min[a]);
    r.max[a] = std::min(r.max[a] + pad, limit.max[a]);
  }
  return r;
}

class Builder {
 public:
  Builder(std::span<const glm::vec3> positions, std::span<const uint32_t> indices,
          const BvhBuildOptions& options)
      : positions_(positions), indices_(indices), options_(options) {}

  // Early split clipping: the references of triangles whose boxes are much larger than their
  // area are replaced by pieces, halving along the box's longest axis. A triangle of box-to-
  // area ratio r is cut 2^ceil(log2(r / threshold)) times, with the smallest power-of-two
  // threshold that keeps the pieces within the budget; boxes of well-shaped triangles (ratio
  // about 2 to 6) stay whole.
  std::vector<Reference> presplit(std::vector<Reference> refs) const {
    constexpr uint32_t kMaxLevels = 10;
    auto n = refs.size();
    auto limit = std::min({static_cast<uint64_t>(double(n) * (1.0 + options_.presplitBudget)),
                           n + kMaxPresplitPieces, kMaxReferences});
    if (n == 0 || limit <= n) return refs;
    std::vector<float> ratio(n);
    for (size_t i = 0; i < n; ++i) {
      uint32_t t = refs[i].triangle;
      const glm::vec3& a = positions_[indices_[3 * t]];
      float area = 0.5f * glm::length(glm::cross(positions_[indices_[3 * t + 1]] - a,
                                                 positions_[indices_[3 * t + 2]] - a));
      ratio[i] = area > 0.0f ? halfArea(refs[i].bounds) / area : 0.0f;
    }
    auto levels = [&](float r, float threshold) {
      uint32_t l = 0;
      while (l < kMaxLevels && r > threshold * float(1u << l)) ++l;
      return l;
    };
    // Below this ratio a triangle's box is no worse than a well-shaped triangle's (2 to 6)
    // by enough to pay for more references.
    float threshold = 32.0f;
    for (;; threshold *= 2.0f) {
      if (threshold > 65536.0f) return refs;  // the budget cannot even cover the worst ones
      uint64_t pieces = 0;
      for (float r : ratio) pieces += uint64_t(1) << levels(r, threshold);
      if (pieces <= limit) break;
    }
    std::vector<Reference> out;
    out.reserve(limit);
    std::vector<std::pair<Reference, uint32_t>> stack;
    for (size_t i = 0; i < n; ++i) {
      stack.push_back({refs[i], levels(ratio[i], threshold)});
      while (!stack.empty()) {
        auto [ref, remaining] = stack.back();
        stack.pop_back();
        int axis = largestAxis(ref.bounds);
        Reference l, r;
        if (remaining > 0) {
          splitReference(ref, axis, ref.bounds.center()[axis], l, r);
        }
        if (remaining == 0 || l.bounds.empty() || r.bounds.empty()) {
          out.push_back(ref);
          continue;
        }
        stack.push_back({r, remaining - 1});
        stack.push_back({l, remaining - 1});
      }
    }
    return out;
  }

  // Builds the binary tree; `order` receives the leaves' triangles in leaf order.
  void build(std::vector<Reference> refs, std::vector<uint32_t>& order,
             std::vector<BvhBinaryNode>& nodes, BvhBuildStats& stats) {
    auto n = refs.size();
    auto budget = std::min<uint64_t>(
        static_cast<uint64_t>(double(n) *
                              (options_.spatialSplits ? options_.duplicationBudget : 0.0f)),
        kMaxReferences - n);
    Bounds3 root;
    for (const Reference& r : refs) root = merge(root, r.bounds);
    rootArea_ = halfArea(root);
    nodes.clear();
    nodes.reserve(2 * n);
    order.clear();
    order.reserve(n + n / 4);
    nodes.emplace_back();
    std::vector<BuildTask> tasks;
    tasks.push_back({0, 0, std::move(refs), budget});
    // The root's split, then its two subtrees on two threads: each writes its own nodes and
    // leaf order, and the right one is appended to the left one's afterwards.
    BuildTask rootTask = std::move(tasks.back());
    tasks.pop_back();
    buildNode(std::move(rootTask), order, nodes, stats, tasks);
    if (tasks.size() != 2 || n < kParallelBuildReferences) {
      runTasks(tasks, order, nodes, stats);
    } else {
      BuildTask right = std::move(tasks.front());  // pushed first
      tasks.erase(tasks.begin());
      uint32_t rightNode = right.node;
      right.node = 0;
      std::vector<BvhBinaryNode> rightNodes(1);
      std::vector<uint32_t> rightOrder;
      BvhBuildStats rightStats;
      std::thread worker([&] {
        std::vector<BuildTask> own;
        own.push_back(std::move(right));
        runTasks(own, rightOrder, rightNodes, rightStats);
      });
      runTasks(tasks, order, nodes, stats);
      worker.join();
      auto nodeOffset = static_cast<uint32_t>(nodes.size()) - 1;  // local node 1 goes here
      auto orderOffset = static_cast<uint32_t>(order.size());
      for (BvhBinaryNode& node : rightNodes)
        node.leftOrFirst += node.isLeaf() ? orderOffset : nodeOffset;
      nodes[rightNode] = rightNodes[0];
      nodes.insert(nodes.end(), rightNodes.begin() + 1, rightNodes.end());
      order.insert(order.end(), rightOrder.begin(), rightOrder.end());
      stats.leafCount += rightStats.leafCount;
      stats.spatialSplitCount += rightStats.spatialSplitCount;
      stats.maxDepth = std::max(stats.maxDepth, rightStats.maxDepth);
    }
    nodes.shrink_to_fit();
    stats.nodeCount = static_cast<uint32_t>(nodes.size());
    stats.referenceCount = static_cast<uint32_t>(order.size());
  }

 private:
  void runTasks(std::vector<BuildTask>& tasks, std::vector<uint32_t>& order,
                std::vector<BvhBinaryNode>& nodes, BvhBuildStats& stats) const {
    while (!tasks.empty()) {
      BuildTask task = std::move(tasks.back());
      tasks.pop_back();
      buildNode(std::move(task), order, nodes, stats, tasks);
    }
  }

  void buildNode(BuildTask task, std::vector<uint32_t>& order, std::vector<BvhBinaryNode>& nodes,
                 BvhBuildStats& stats, std::vector<BuildTask>& tasks) const {
    std::vector<Reference>& refs = task.refs;
    Bounds3 bounds, centroidBounds;
    for (const Reference& r : refs) {
      bounds = merge(bounds, r.bounds);
      centroidBounds.extend(r.centroid());
    }
    nodes[task.node].boundsMin = bounds.min;
    nodes[task.node].boundsMax = bounds.max;
    stats.maxDepth = std::max(stats.maxDepth, task.depth);

    auto count = static_cast<uint32_t>(refs.size());
    float nodeArea = halfArea(bounds);
    bool mustSplit = count > options_.maxLeafTriangles;
    // Close to the depth limit, only balanced splits still guarantee reaching small leaves.
    bool balanced =
        task.depth + 1 + levelsToLeaves(count, options_.maxLeafTriangles) > options_.maxDepth;
    std::vector<Reference> left, right;
    int axis = -1;
    if (count > 1 && !balanced && nodeArea > 0.0f) {
      ObjectSplit object = findObjectSplit(refs, centroidBounds, nodeArea);
      SpatialSplit spatial;
      if (options_.spatialSplits && task.budget > 0 && object.axis >= 0) {
        float overlap = halfArea(intersection(object.left, object.right));
        if (overlap > options_.spatialSplitAlpha * rootArea_)
          spatial = findSpatialSplit(refs, bounds, nodeArea);
      }
      float leafCost = options_.intersectionCost * static_cast<float>(count);
      float best = std::min(object.cost, spatial.cost);
      if (mustSplit || best < leafCost) {
        bool fits = uint64_t(spatial.leftCount) + spatial.rightCount <= count + task.budget;
        if (spatial.axis >= 0 && spatial.cost < object.cost && fits) {
          partitionSpatial(refs, spatial, left, right);
          if (!left.empty() && !right.empty() && left.size() < count && right.size() < count) {
            axis = spatial.axis;
            ++stats.spatialSplitCount;
          } else {
            left.clear();
            right.clear();
          }
        }
        if (axis < 0 && object.axis >= 0) {
          axis = object.axis;
          partitionObject(refs, centroidBounds, object, left, right);
        }
      }
    }
    if (axis < 0 && mustSplit) {
      axis = largestAxis(centroidBounds);
      partitionAtMedian(refs, axis, left, right);
    }

    if (axis < 0) {
      // Pieces of one triangle that end in the same leaf need testing once.
      std::vector<uint32_t> leaf(refs.size());
      for (size_t i = 0; i < refs.size(); ++i) leaf[i] = refs[i].triangle;
      std::sort(leaf.begin(), leaf.end());
      leaf.erase(std::unique(leaf.begin(), leaf.end()), leaf.end());
      nodes[task.node].leftOrFirst = static_cast<uint32_t>(order.size());
      nodes[task.node].countAndAxis = static_cast<uint32_t>(leaf.size());
      order.insert(order.end(), leaf.begin(), leaf.end());
      ++stats.leafCount;
      return;
    }
    // What is left of the budget is shared by the children in proportion to their size, so
    // that the first subtree built cannot spend it all.
    uint64_t total = left.size() + right.size();
    uint64_t remaining = task.budget - std::min<uint64_t>(task.budget, total - count);
    uint64_t leftBudget = remaining * left.size() / total;
    refs = {};  // the children's lists replace this one
    auto first = static_cast<uint32_t>(nodes.size());
    nodes.emplace_back();
    nodes.emplace_back();
    nodes[task.node].leftOrFirst = first;
    nodes[task.node].countAndAxis = static_cast<uint32_t>(axis) << BvhBinaryNode::kAxisShift;
    // Right first so the left subtree is built (and laid out) next: better memory locality.
    tasks.push_back({first + 1, task.depth + 1, std::move(right), remaining - leftBudget});
    tasks.push_back({first, task.depth + 1, std::move(left), leftBudget});
  }

  float splitCost(float leftArea, uint32_t leftCount, float rightArea, uint32_t rightCount,
                  float nodeArea) const {
    return options_.traversalCost + options_.intersectionCost *
                                        (leftArea * static_cast<float>(leftCount) +
                                         rightArea * static_cast<float>(rightCount)) /
                                        nodeArea;
  }

  ObjectSplit findObjectSplit(const std::vector<Reference>& refs, const Bounds3& centroidBounds,
                              float nodeArea) const {
    const uint32_t binCount = options_.binCount;
    std::array<std::array<Bin, kMaxBins>, 3> bins{};
    glm::vec3 extent = centroidBounds.diagonal();
    glm::vec3 scale;
    for (int a = 0; a < 3; ++a)
      scale[a] = extent[a] > 0.0f ? static_cast<float>(binCount) / extent[a] : 0.0f;
    for (const Reference& r : refs) {
      glm::vec3 c = r.centroid();
      for (int a = 0; a < 3; ++a) {
        if (extent[a] <= 0.0f) continue;
        Bin& bin = bins[a][binOf(c[a], centroidBounds.min[a], scale[a], binCount)];
        ++bin.count;
        bin.bounds = merge(bin.bounds, r.bounds);
      }
    }
    ObjectSplit best;
    auto total = static_cast<uint32_t>(refs.size());
    for (int a = 0; a < 3; ++a) {
      if (extent[a] <= 0.0f) continue;
      // Sweep from the right to get, for every plane, everything on its right.
      std::array<Bounds3, kMaxBins> rightBounds;
      Bounds3 acc;
      for (uint32_t b = binCount - 1; b > 0; --b) {
        acc = merge(acc, bins[a][b].bounds);
        rightBounds[b - 1] = acc;
      }
      Bounds3 leftBounds;
      uint32_t leftCount = 0;
      for (uint32_t b = 0; b + 1 < binCount; ++b) {
        leftBounds = merge(leftBounds, bins[a][b].bounds);
        leftCount += bins[a][b].count;
        uint32_t rightCount = total - leftCount;
        if (leftCount == 0 || rightCount == 0) continue;
        float cost = splitCost(halfArea(leftBounds), leftCount, halfArea(rightBounds[b]),
                               rightCount, nodeArea);
        if (cost < best.cost) best = {a, b, cost, leftBounds, rightBounds[b]};
      }
    }
    return best;
  }

  // The parts of a triangle (clipped to `box`) on either side of the plane x[axis] = plane.
  void splitReference(const Reference& ref, int axis, float plane, Reference& left,
                      Reference& right) const {
    left.triangle = right.triangle = ref.triangle;
    Bounds3 l, r;
    uint32_t t = ref.triangle;
    const glm::vec3* v[3] = {&positions_[indices_[3 * t]], &positions_[indices_[3 * t + 1]],
                             &positions_[indices_[3 * t + 2]]};
    for (int e = 0; e < 3; ++e) {
      const glm::vec3& p = *v[e];
      const glm::vec3& q = *v[(e + 1) % 3];
      float pa = p[axis], qa = q[axis];
      if (pa <= plane) l.extend(p);
      if (pa >= plane) r.extend(p);
      if ((pa < plane && qa > plane) || (pa > plane && qa < plane)) {
        glm::vec3 x = p + (q - p) * ((plane - pa) / (qa - pa));
        x[axis] = plane;
        l.extend(x);
        r.extend(x);
      }
    }
    l.max[axis] = std::min(l.max[axis], plane);
    r.min[axis] = std::max(r.min[axis], plane);
    left.bounds = padded(intersection(l, ref.bounds), ref.bounds, axis);
    right.bounds = padded(intersection(r, ref.bounds), ref.bounds, axis);
    left.bounds.max[axis] = std::min(left.bounds.max[axis], plane);
    right.bounds.min[axis] = std::max(right.bounds.min[axis], plane);
  }

  SpatialSplit findSpatialSplit(const std::vector<Reference>& refs, const Bounds3& bounds,
                                float nodeArea) const {
    const uint32_t binCount = options_.spatialBinCount;
    SpatialSplit best;
    glm::vec3 extent = bounds.diagonal();
    for (int a = 0; a < 3; ++a) {
      if (!(extent[a] > 0.0f)) continue;
      std::array<Bin, kMaxBins> bins{};
      std::array<uint32_t, kMaxBins> entries{}, exits{};
      float scale = static_cast<float>(binCount) / extent[a];
      float width = extent[a] / static_cast<float>(binCount);
      auto planeAfter = [&](uint32_t b) { return bounds.min[a] + width * float(b + 1); };
      for (const Reference& ref : refs) {
        uint32_t b0 = binOf(ref.bounds.min[a], bounds.min[a], scale, binCount);
        uint32_t b1 = binOf(ref.bounds.max[a], bounds.min[a], scale, binCount);
        ++entries[b0];
        ++exits[b1];
        Reference rest = ref;
        for (uint32_t b = b0; b < b1; ++b) {
          Reference l, r;
          splitReference(rest, a, planeAfter(b), l, r);
          bins[b].bounds = merge(bins[b].bounds, l.bounds);
          rest = r;
        }
        bins[b1].bounds = merge(bins[b1].bounds, rest.bounds);
      }
      std::array<Bounds3, kMaxBins> rightBounds;
      std::array<uint32_t, kMaxBins> rightCounts{};
      Bounds3 acc;
      uint32_t accCount = 0;
      for (uint32_t b = binCount - 1; b > 0; --b) {
        acc = merge(acc, bins[b].bounds);
        accCount += exits[b];
        rightBounds[b - 1] = acc;
        rightCounts[b - 1] = accCount;
      }
      Bounds3 leftBounds;
      uint32_t leftCount = 0;
      for (uint32_t b = 0; b + 1 < binCount; ++b) {
        leftBounds = merge(leftBounds, bins[b].bounds);
        leftCount += entries[b];
        uint32_t rightCount = rightCounts[b];
        if (leftCount == 0 || rightCount == 0) continue;
        float cost = splitCost(halfArea(leftBounds), leftCount, halfArea(rightBounds[b]),
                               rightCount, nodeArea);
        if (cost < best.cost)
          best = {a, planeAfter(b), cost, leftBounds, rightBounds[b], leftCount, rightCount};
      }
    }
    return best;
  }

  void partitionSpatial(const std::vector<Reference>& refs, const SpatialSplit& split,
                        std::vector<Reference>& left, std::vector<Reference>& right) const {
    int a = split.axis;
    left.reserve(split.leftCount);
    right.reserve(split.rightCount);
    Bounds3 leftBounds = split.left, rightBounds = split.right;
    auto nl = static_cast<float>(split.leftCount), nr = static_cast<float>(split.rightCount);
    for (const Reference& ref : refs) {
      if (ref.bounds.max[a] <= split.plane) {
        left.push_back(ref);
      } else if (ref.bounds.min[a] >= split.plane) {
        right.push_back(ref);
      } else {
        // Unsplitting: the whole reference on one side may cost less than both halves.
        float splitC = halfArea(leftBounds) * nl + halfArea(rightBounds) * nr;
        float allLeft =
            halfArea(merge(leftBounds, ref.bounds)) * nl + halfArea(rightBounds) * (nr - 1);
        float allRight =
            halfArea(leftBounds) * (nl - 1) + halfArea(merge(rightBounds, ref.bounds)) * nr;
        if (allLeft < splitC && allLeft <= allRight) {
          left.push_back(ref);
          leftBounds = merge(leftBounds, ref.bounds);
          nr -= 1;
        } else if (allRight < splitC) {
          right.push_back(ref);
          rightBounds = merge(rightBounds, ref.bounds);
          nl -= 1;
        } else {
          Reference l, r;
          splitReference(ref, a, split.plane, l, r);
          // A box padded past the piece it bounds can straddle a plane the piece does not.
          if (!l.bounds.empty()) left.push_back(l);
          if (!r.bounds.empty()) right.push_back(r);
        }
      }
    }
  }

  void partitionObject(const std::vector<Reference>& refs, const Bounds3& centroidBounds,
                       const ObjectSplit& split, std::vector<Reference>& left,
                       std::vector<Reference>& right) const {
    int a = split.axis;
    float scale = static_cast<float>(options_.binCount) / centroidBounds.diagonal()[a];
    for (const Reference& r : refs) {
      bool isLeft =
          binOf(r.centroid()[a], centroidBounds.min[a], scale, options_.binCount) <= split.bin;
      (isLeft ? left : right).push_back(r);
    }
  }

  // Fallback when SAH cannot separate the references (identical centroids) or the depth limit
  // is near: halve the list by centroid order (or arbitrarily, if all centroids coincide).
  static void partitionAtMedian(std::vector<Reference>& refs, int axis,
                                std::vector<Reference>& left, std::vector<Reference>& right) {
    size_t mid = refs.size() / 2;
    std::nth_element(refs.begin(), refs.begin() + mid, refs.end(),
                     [&](const Reference& x, const Reference& y) {
                       return x.centroid()[axis] < y.centroid()[axis];
                     });
    left.assign(refs.begin(), refs.begin() + mid);
    right.assign(refs.begin() + mid, refs.end());
  }

  static int largestAxis(const Bounds3& b) {
    glm::vec3 d = b.diagonal();
    if (d.x >= d.y && d.x >= d.z) return 0;
    return d.y >= d.z ? 1 : 2;
  }

  std::span<const glm::vec3> positions_;
  std::span<const uint32_t> indices_;
  const BvhBuildOptions& options_;
  float rootArea_ = 0.0f;
};

float computeSahCost(const std::vector<BvhBinaryNode>& nodes, const BvhBuildOptions& options) {
  if (nodes.empty()) return 0.0f;
  auto areaOf = [](const BvhBinaryNode& n) { return halfArea(Bounds3{n.boundsMin, n.boundsMax}); };
  float rootArea = areaOf(nodes[0]);
  if (rootArea <= 0.0f) return 0.0f;
  double cost = 0.0;
  for (const BvhBinaryNode& n : nodes) {
    double relative = areaOf(n) / rootArea;
    cost += n.isLeaf() ? relative * options.intersectionCost * n.triangleCount()
                       : relative * options.traversalCost;
  }
  return static_cast<float>(cost);
}

// ---------------------------------------------------------------------------------------------
// Collapse into 4-wide nodes

class Collapser {
 public:
  // `width` 2 keeps the binary tree's shape (one push per level: never more stack entries
  // than the binary depth), for trees whose 4-wide collapse would overflow the stack.
  Collapser(const std::vector<BvhBinaryNode>& binary, std::vector<BvhNode>& wide, uint32_t width)
      : binary_(binary), wide_(wide), width_(width) {}

  // Returns the most stack entries a traversal below (and including) this wide node pushes.
  uint32_t collapse(uint32_t binaryIndex, uint32_t wideIndex) {
    // Open the interior child with the largest box until there are four children: the
    // children a ray is most likely to visit are then tested together.
    std::array<uint32_t, kBvhWidth> children{};
    uint32_t count = 0;
    const BvhBinaryNode& root = binary_[binaryIndex];
    if (root.isLeaf()) {
      children[count++] = binaryIndex;
    } else {
      children[count++] = root.leftOrFirst;
      children[count++] = root.leftOrFirst + 1;
    }
    while (count < width_) {
      int open = -1;
      float largest = -1.0f;
      for (uint32_t i = 0; i < count; ++i) {
        const BvhBinaryNode& c = binary_[children[i]];
        float area = halfArea(Bounds3{c.boundsMin, c.boundsMax});
        if (!c.isLeaf() && area > largest) {
          largest = area;
          open = int(i);
        }
      }
      if (open < 0) break;
      uint32_t first = binary_[children[open]].leftOrFirst;
      // Keep the spatial order of the binary tree: the right child goes next to the left.
      for (uint32_t i = count; i > uint32_t(open) + 1; --i) children[i] = children[i - 1];
      children[open] = first;
      children[open + 1] = first + 1;
      ++count;
    }
    uint32_t deepest = 0;
    for (uint32_t i = 0; i < count; ++i) {
      const BvhBinaryNode& c = binary_[children[i]];
      wide_[wideIndex].minX[i] = c.boundsMin.x;
      wide_[wideIndex].minY[i] = c.boundsMin.y;
      wide_[wideIndex].minZ[i] = c.boundsMin.z;
      wide_[wideIndex].maxX[i] = c.boundsMax.x;
      wide_[wideIndex].maxY[i] = c.boundsMax.y;
      wide_[wideIndex].maxZ[i] = c.boundsMax.z;
      if (c.isLeaf()) {
        wide_[wideIndex].child[i] = BvhNode::leafEntry(c.leftOrFirst, c.triangleCount());
        continue;
      }
      auto next = static_cast<uint32_t>(wide_.size());
      if (next > kBvhIndexMask) throw Error("buildBvh: too many nodes for 28-bit node entries");
      wide_.emplace_back();
      wide_[wideIndex].child[i] = next;
      deepest = std::max(deepest, collapse(children[i], next));
    }
    return count - 1 + deepest;
  }

 private:
  const std::vector<BvhBinaryNode>& binary_;
  std::vector<BvhNode>& wide_;
  uint32_t width_;
};

}  // namespace

// ---------------------------------------------------------------------------------------------
// Compressed nodes

namespace {

constexpr int kMinStepExponent = -126;  // the smallest normal float step
constexpr uint32_t kQuantizedMax = 255;

float stepOf(uint32_t exponentField) {
  return std::bit_cast<float>(exponentField << 23);
}

// The smallest power of two step (as a float exponent field) that covers `extent` in 255 steps.
// A box no float can hold (only from non-finite input, which loaders reject) gets the largest.
uint32_t stepExponentField(double extent) {
  constexpr int kMaxStepExponent = 127;
  int exponent = kMinStepExponent;
  if (!std::isfinite(extent)) {
    exponent = kMaxStepExponent;
  } else if (extent > 0.0) {
    exponent = std::max(exponent, int(std::ceil(std::log2(extent / kQuantizedMax))));
    while (exponent < kMaxStepExponent && std::ldexp(double(kQuantizedMax), exponent) < extent)
      ++exponent;
  }
  return uint32_t(exponent + 127);
}

}  // namespace

BvhCompressedNode BvhCompressedNode::compress(const BvhNode& node) {
  BvhCompressedNode c;
  c.child = node.child;
  glm::vec3 lower(kInf), upper(-kInf);
  for (uint32_t i = 0; i < kBvhWidth; ++i) {
    if (!node.hasChild(i)) continue;
    lower = glm::min(lower, node.childMin(i));
    upper = glm::max(upper, node.childMax(i));
  }
  if (!(lower.x <= upper.x)) lower = upper = glm::vec3(0.0f);  // no child at all
  c.origin = lower;
  uint32_t fields[3];
  for (int a = 0; a < 3; ++a) {
    fields[a] = stepExponentField(double(upper[a]) - double(lower[a]));
    c.scaleExponents |= fields[a] << (8 * a);
  }
  for (uint32_t i = 0; i < kBvhWidth; ++i) {
    uint32_t q[6] = {kQuantizedMax, 0, kQuantizedMax, 0, kQuantizedMax, 0};  // empty
    if (node.hasChild(i)) {
      for (int a = 0; a < 3; ++a) {
        // Exact in double: float differences, a power of two step. Rounded outwards.
        double step = double(stepOf(fields[a]));
        double lo = std::floor((double(node.childMin(i)[a]) - double(lower[a])) / step);
        double hi = std::ceil((double(node.childMax(i)[a]) - double(lower[a])) / step);
        q[2 * a] = uint32_t(std::clamp(lo, 0.0, double(kQuantizedMax)));
        q[2 * a + 1] = uint32_t(std::clamp(hi, 0.0, double(kQuantizedMax)));
      }
    }
    for (int k = 0; k < 4; ++k) c.quantizedXY[k] |= q[k] << (8 * i);
    for (int k = 0; k < 2; ++k) c.quantizedZ[k] |= q[4 + k] << (8 * i);
  }
  return c;
}

glm::vec3 BvhCompressedNode::step() const {
  return {stepOf(scaleExponents & 0xffu), stepOf((scaleExponents >> 8) & 0xffu),
          stepOf((scaleExponents >> 16) & 0xffu)};
}

glm::vec3 BvhCompressedNode::childMin(uint32_t i) const {
  glm::vec3 q(float((quantizedXY.x >> (8 * i)) & 0xffu), float((quantizedXY.z >> (8 * i)) & 0xffu),
              float((quantizedZ.x >> (8 * i)) & 0xffu));
  return origin + q * step();
}

glm::vec3 BvhCompressedNode::childMax(uint32_t i) const {
  glm::vec3 q(float((quantizedXY.y >> (8 * i)) & 0xffu), float((quantizedXY.w >> (8 * i)) & 0xffu),
              float((quantizedZ.y >> (8 * i)) & 0xffu));
  return origin + q * step();
}

namespace {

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
  WatertightRay sheared;
};

// Entry distance of the ray into child i's box, or +inf when it misses within (tMin, tMax).
float slabEntry(const PreparedRay& ray, const BvhCompressedNode& node, uint32_t i, float tMax) {
  if (!node.hasChild(i)) return kInf;
  glm::vec3 lo = node.childMin(i), hi = node.childMax(i);
  float tNear = ray.tMin;
  float tFar = tMax;
  for (int a = 0; a < 3; ++a) {
    float t0 = (lo[a] - ray.origin[a]) * ray.invDirection[a];
    float t1 = (hi[a] - ray.origin[a]) * ray.invDirection[a];
    if (t0 > t1) std::swap(t0, t1);
    t1 *= kSlabFarScale;
    // Written so that NaN (0 * inf for a ray in a slab plane) leaves the interval unchanged.
    tNear = t0 > tNear ? t0 : tNear;
    tFar = t1 < tFar ? t1 : tFar;
  }
  return tNear <= tFar ? tNear : kInf;
}

PreparedRay prepare(const Ray& ray) {
  return {ray.origin, 1.0f / ray.direction, ray.tMin, prepareWatertight(ray)};
}

struct StackEntry {
  uint32_t child;  // a BvhNode::child entry
  float t;         // where the ray enters its box
};

// Visits leaves roughly front to back: at each node the nearest child first, the others
// pushed far to near. `onLeaf(first, count)` returns true to stop; entries that start beyond
// tMax (which onLeaf may shrink) are dropped when popped.
template <typename LeafFn>
void traverse(const Bvh& bvh, const PreparedRay& pray, const float& tMax, LeafFn&& onLeaf,
              TraversalCounts* counts = nullptr) {
  if (bvh.compressedNodes.empty()) return;
  std::array<StackEntry, kBvhStackSize> stack;
  uint32_t sp = 0;
  uint32_t current = 0;  // the root, an interior entry
  while (true) {
    bool descend = false;
    if (current >> kBvhLeafCountShift) {
      if (counts) counts->steps.push_back(current >> kBvhLeafCountShift);
      if (onLeaf(current & kBvhIndexMask, current >> kBvhLeafCountShift)) return;
    } else {
      if (counts) counts->steps.push_back(0);
      const BvhCompressedNode& node = bvh.compressedNodes[current];
      std::array<StackEntry, kBvhWidth> c;
      for (uint32_t i = 0; i < kBvhWidth; ++i)
        c[i] = {node.child[i], slabEntry(pray, node, i, tMax)};
      // A sorting network, as the GLSL has: ascending entry distance.
      auto order = [&](int x, int y) {
        if (c[y].t < c[x].t) std::swap(c[x], c[y]);
      };
      order(0, 1);
      order(2, 3);
      order(0, 2);
      order(1, 3);
      order(1, 2);
      for (int i = kBvhWidth - 1; i > 0; --i) {
        if (c[i].t != kInf) stack[sp++] = c[i];
      }
      if (c[0].t != kInf) {
        current = c[0].child;
        descend = true;
      }
    }
    if (descend) continue;
    while (sp > 0 && stack[sp - 1].t > tMax) --sp;
    if (sp == 0) return;
    current = stack[--sp].child;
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

  std::vector<Reference> refs(n);
  for (size_t i = 0; i < n; ++i) {
    Bounds3 b;
    for (int k = 0; k < 3; ++k) b.extend(positions[indices[3 * i + k]]);
    refs[i] = {b, static_cast<uint32_t>(i)};
  }
  std::vector<uint32_t> order;
  Builder builder(positions, indices, options);
  builder.build(builder.presplit(std::move(refs)), order, bvh.binaryNodes, bvh.stats);

  bvh.triangles.resize(order.size());
  for (size_t i = 0; i < order.size(); ++i) {
    uint32_t t = order[i];
    BvhTriangle& out = bvh.triangles[i];
    out.v0 = positions[indices[3 * t]];
    out.v1 = positions[indices[3 * t + 1]];
    out.v2 = positions[indices[3 * t + 2]];
    out.triangleIndex = t;
  }
  bvh.stats.sahCost = computeSahCost(bvh.binaryNodes, options);

  for (uint32_t width : {kBvhWidth, 2u}) {
    bvh.nodes.clear();
    bvh.nodes.reserve(bvh.binaryNodes.size() / 2 + 1);
    bvh.nodes.emplace_back();
    bvh.stats.maxStackEntries = Collapser(bvh.binaryNodes, bvh.nodes, width).collapse(0, 0);
    if (bvh.stats.maxStackEntries <= kBvhStackSize) break;
  }
  bvh.stats.wideNodeCount = static_cast<uint32_t>(bvh.nodes.size());
  bvh.compressedNodes.reserve(bvh.nodes.size());
  for (const BvhNode& node : bvh.nodes)
    bvh.compressedNodes.push_back(BvhCompressedNode::compress(node));
  bvh.stats.buildSeconds =
      std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  return bvh;
}

Bvh buildBvh(const Scene& scene, const BvhBuildOptions& options) {
  std::vector<glm::vec3> positions(scene.vertices.size());
  for (size_t i = 0; i < positions.size(); ++i) positions[i] = scene.vertices[i].position;
  return buildBvh(positions, scene.indices, options);
}

WatertightRay prepareWatertight(const Ray& ray) {
  WatertightRay w;
  w.origin = ray.origin;
  glm::vec3 d = glm::abs(ray.direction);
  w.kz = d.x > d.y ? (d.x > d.z ? 0 : 2) : (d.y > d.z ? 1 : 2);
  w.kx = (w.kz + 1) % 3;
  w.ky = (w.kx + 1) % 3;
  // Swapping keeps the winding, so the sign of the determinant still tells the face.
  if (ray.direction[w.kz] < 0.0f) std::swap(w.kx, w.ky);
  float dz = ray.direction[w.kz];
  w.shear = {ray.direction[w.kx] / dz, ray.direction[w.ky] / dz, 1.0f / dz};
  return w;
}

std::optional<Hit> intersectTriangle(const Ray& ray, const WatertightRay& w,
                                     const BvhTriangle& tri) {
  glm::vec3 a = tri.v0 - w.origin, b = tri.v1 - w.origin, c = tri.v2 - w.origin;
  // Shear so the ray runs along +z: only x and y decide whether it hits.
  float ax = a[w.kx] - w.shear.x * a[w.kz], ay = a[w.ky] - w.shear.y * a[w.kz];
  float bx = b[w.kx] - w.shear.x * b[w.kz], by = b[w.ky] - w.shear.y * b[w.kz];
  float cx = c[w.kx] - w.shear.x * c[w.kz], cy = c[w.ky] - w.shear.y * c[w.kz];
  // Edge functions; each is the weight of the vertex opposite the edge. A shared edge gives
  // exactly negated values in its two triangles, which is what makes the test watertight.
  float u = cx * by - cy * bx;
  float v = ax * cy - ay * cx;
  float e = bx * ay - by * ax;
  if ((u < 0.0f || v < 0.0f || e < 0.0f) && (u > 0.0f || v > 0.0f || e > 0.0f)) return std::nullopt;
  float det = u + v + e;
  // Rays in the triangle's plane and degenerate triangles never hit (this also rejects NaN).
  if (!(std::abs(det) > 0.0f)) return std::nullopt;
  float tScaled = u * (w.shear.z * a[w.kz]) + v * (w.shear.z * b[w.kz]) + e * (w.shear.z * c[w.kz]);
  float invDet = 1.0f / det;
  float t = tScaled * invDet;
  if (!(t > ray.tMin && t < ray.tMax)) return std::nullopt;
  return Hit{t, {v * invDet, e * invDet}, tri.triangleIndex};
}

std::optional<Hit> intersectTriangle(const Ray& ray, const BvhTriangle& tri) {
  return intersectTriangle(ray, prepareWatertight(ray), tri);
}

uint64_t TraversalCounts::nodeVisits() const {
  return uint64_t(std::count(steps.begin(), steps.end(), 0u));
}

uint64_t TraversalCounts::triangleTests() const {
  uint64_t tests = 0;
  for (uint32_t s : steps) tests += s;
  return tests;
}

std::optional<Hit> intersectClosest(const Bvh& bvh, const Ray& ray, TraversalCounts* counts) {
  Ray current = ray;
  std::optional<Hit> closest;
  PreparedRay pray = prepare(ray);
  traverse(
      bvh, pray, current.tMax,
      [&](uint32_t first, uint32_t count) {
        for (uint32_t i = first; i < first + count; ++i) {
          if (auto hit = intersectTriangle(current, pray.sheared, bvh.triangles[i])) {
            closest = hit;
            current.tMax = hit->t;
          }
        }
        return false;
      },
      counts);
  return closest;
}

bool intersectAny(const Bvh& bvh, const Ray& ray) {
  bool occluded = false;
  PreparedRay pray = prepare(ray);
  traverse(bvh, pray, ray.tMax, [&](uint32_t first, uint32_t count) {
    for (uint32_t i = first; i < first + count; ++i) {
      if (intersectTriangle(ray, pray.sheared, bvh.triangles[i])) {
        occluded = true;
        return true;
      }
    }
    return false;
  });
  return occluded;
}

}  // namespace guidegraph
