// guidegraph BVH: a bounding volume hierarchy over triangles, built on the CPU and laid out for
// a stack-based traversal in GLSL (no ray tracing extensions needed).
//
// The builder makes a binary tree by binned SAH with spatial splits (SBVH, Stich et al. 2009):
// where the children of the best object split would overlap, it also tries planes that cut
// triangles, and a triangle cut by a chosen plane is referenced from both sides with its
// bounds clipped to each (long thin diagonal triangles, whose boxes are mostly empty, are
// what this fixes). The binary tree is then collapsed into 4-wide nodes, which the GPU and
// the CPU reference walk nearest child first. Triangles are tested with the watertight
// algorithm of Woop, Benthin and Wald (2013): a ray through a shared edge or vertex never
// slips between the triangles that meet there.
//
// GPU layout (std430, 16-byte aligned structs): the 4-wide nodes compressed to 64 bytes
// (BvhCompressedNode below: child boxes as bytes from the node's corner), and
//
//   struct BvhTriangle {        // 48 bytes, in leaf order; a triangle that spatial splits cut
//     vec3 v0; uint triangleIndex;   // is here once for each leaf it is in
//     vec3 v1; uint pad0;            // triangleIndex: the Scene triangle (material, normals..)
//     vec3 v2; uint pad1;
//   };
//
// Node 0 is the root; a scene of a few triangles is a root whose only child is a leaf.
// Traversal sketch (closest hit), matching intersectClosest() below. slab() is the usual slab
// test returning the entry distance, with the far distances scaled by (1 + 2 * gamma(3)) so
// rounding never culls a flat box around an axis-aligned wall; the stack keeps each entry's
// distance so that what lies beyond the closest hit so far is dropped unvisited:
//
//   stack = []; current = root node
//   loop:
//     if current is a leaf: test its triangles, shrinking tMax
//     else: t[i] = slab(child i) for the 4 children (inf: missed or empty), sort them by t,
//           push all hit children but the nearest, far ones first; current = the nearest
//           (or pop, if none was hit)
//     pop entries until one starts before tMax; stop when the stack is empty
//
// The stack never holds more than Bvh::stats.maxStackEntries (<= kBvhStackSize) entries.
//
// Storage buffers on the target are capped at 128 MiB: nodes and triangles are plain flat
// vectors so callers can split them across several buffers if they ever exceed that
// (Sponza, 187k triangles: 3.4 MiB of compressed nodes, 11 MiB of triangles; the sliver
// room, 82k triangles cut into 558k references: 5.4 + 26 MiB).

#pragma once

#include <cstdint>
#include <glm/glm.hpp>
#include <limits>
#include <optional>
#include <span>
#include <vector>

namespace guidegraph {

struct Scene;

// A node of the binary tree the builder makes (Bvh::binaryNodes): kept for statistics and
// tests; the GPU and the traversal below use the 4-wide BvhNode.
struct BvhBinaryNode {
  static constexpr uint32_t kCountMask = (1u << 30) - 1;
  static constexpr uint32_t kAxisShift = 30;

  glm::vec3 boundsMin{0.0f};
  uint32_t leftOrFirst = 0;  // interior: left child, the right is leftOrFirst + 1; leaf: first
                             // triangle
  glm::vec3 boundsMax{0.0f};
  uint32_t countAndAxis = 0;  // bits 0..29 triangle count (0: interior), 30..31 split axis

  bool isLeaf() const { return triangleCount() != 0; }
  uint32_t triangleCount() const { return countAndAxis & kCountMask; }
  uint32_t splitAxis() const { return countAndAxis >> kAxisShift; }
};
static_assert(sizeof(BvhBinaryNode) == 32);

constexpr uint32_t kBvhWidth = 4;
constexpr uint32_t kBvhEmptyChild = 0xffffffffu;
constexpr uint32_t kBvhLeafCountShift = 28;
constexpr uint32_t kBvhMaxLeafTriangles = 15;  // what 4 bits of a child entry hold
constexpr uint32_t kBvhIndexMask = (1u << kBvhLeafCountShift) - 1;
// Entries of the traversal stack (BVH_STACK_SIZE in passes/common/scene_bvh.glsl). A 4-wide
// node pushes up to 3, so this is more than the binary depth limit (63); a tree that could
// still need more is collapsed 2-wide instead.
constexpr uint32_t kBvhStackSize = 96;

// One 4-wide node: the boxes of up to four children, as the GPU reads them.
struct BvhNode {
  glm::vec4 minX{0.0f}, maxX{0.0f}, minY{0.0f}, maxY{0.0f}, minZ{0.0f}, maxZ{0.0f};
  glm::uvec4 child{kBvhEmptyChild};

  static uint32_t leafEntry(uint32_t first, uint32_t count) {
    return count << kBvhLeafCountShift | first;
  }
  bool hasChild(uint32_t i) const { return child[i] != kBvhEmptyChild; }
  bool isLeaf(uint32_t i) const { return hasChild(i) && leafCount(i) != 0; }
  uint32_t leafCount(uint32_t i) const { return child[i] >> kBvhLeafCountShift; }
  // An interior child's node index or a leaf's first triangle.
  uint32_t index(uint32_t i) const { return child[i] & kBvhIndexMask; }
  glm::vec3 childMin(uint32_t i) const { return {minX[i], minY[i], minZ[i]}; }
  glm::vec3 childMax(uint32_t i) const { return {maxX[i], maxY[i], maxZ[i]}; }
};
static_assert(sizeof(BvhNode) == 112, "BvhNode must match its std430 layout");

// A BvhNode as the GPU and the CPU reference read it, 64 bytes in place of 112: each child box
// stored as 8-bit offsets from the node's lower corner in steps of a power of two per axis
// (Ylitie, Karras and Laine 2017), rounded outwards so it always contains the exact box.
//
//   struct BvhCompressedNode {   // 64 bytes
//     vec3 origin;               // the lower corner of the union of the child boxes
//     uint scaleExponents;       // bits 0..7, 8..15, 16..23: the float exponent field of the
//                                // step along x, y, z (step = uintBitsToFloat(e << 23))
//     uvec4 child;               // as in BvhNode
//     uvec4 quantizedXY;         // byte i of each: child i's lower x, upper x, lower y, upper y
//     uvec4 quantizedZ;          // child i's lower z, upper z; z, w unused
//   };
//   child box along axis a: [origin[a] + lower * step[a], origin[a] + upper * step[a]]
//
// An empty child is kBvhEmptyChild in `child` (its bytes are lower 255, upper 0).
struct BvhCompressedNode {
  glm::vec3 origin{0.0f};
  uint32_t scaleExponents = 0;
  glm::uvec4 child{kBvhEmptyChild};
  glm::uvec4 quantizedXY{0u};
  glm::uvec4 quantizedZ{0u};

  static BvhCompressedNode compress(const BvhNode& node);
  glm::vec3 step() const;
  // The box of child i that traversal tests: contains BvhNode's, rounded outwards.
  glm::vec3 childMin(uint32_t i) const;
  glm::vec3 childMax(uint32_t i) const;
  bool hasChild(uint32_t i) const { return child[i] != kBvhEmptyChild; }
};
static_assert(sizeof(BvhCompressedNode) == 64, "BvhCompressedNode must match its std430 layout");

struct BvhTriangle {
  glm::vec3 v0{0.0f};
  uint32_t triangleIndex = 0;
  glm::vec3 v1{0.0f};
  uint32_t pad0 = 0;
  glm::vec3 v2{0.0f};
  uint32_t pad1 = 0;
};
static_assert(sizeof(BvhTriangle) == 48, "BvhTriangle must match its std430 layout");

struct BvhBuildOptions {
  uint32_t binCount = 16;         // SAH bins per axis (2..64)
  uint32_t maxLeafTriangles = 4;  // leaves hold 1..maxLeafTriangles triangles (at most 15)
  float traversalCost = 1.0f;     // SAH cost of visiting a node, relative to...
  float intersectionCost = 1.0f;  // ...the cost of one ray-triangle test
  uint32_t maxDepth = 48;         // of the binary tree; leave room for log2(N)
  // Spatial splits (SBVH). They are tried at nodes whose best object split leaves children
  // overlapping by more than spatialSplitAlpha of the root's surface area (Stich et al.'s
  // alpha), and taken while they add at most duplicationBudget x the references the build
  // started with; each split shares what is left between its children by their size.
  bool spatialSplits = true;
  uint32_t spatialBinCount = 16;    // 2..64
  float spatialSplitAlpha = 1e-3f;  // Stich et al. use 1e-5: a better tree, 3x the build time
  float duplicationBudget = 0.5f;
  // Early split clipping (Ernst and Greiner 2007) before the build: triangles whose box is
  // much larger than they are (slivers diagonal to the axes) are cut in halves along their
  // box's longest axis, the worst most often, into at most (1 + presplitBudget) x the
  // triangle count references. Spatial splits alone cannot fix a surface made only of slivers:
  // every point of it lies in the boxes of about aspect-ratio many of them.
  float presplitBudget = 7.0f;
};

struct BvhBuildStats {
  double buildSeconds = 0.0;
  uint32_t nodeCount = 0;       // binary nodes
  uint32_t leafCount = 0;       // binary leaves
  uint32_t maxDepth = 0;        // of the binary tree, root = depth 0
  float sahCost = 0.0f;         // of the binary tree: expected cost per ray, in units of
                                // intersectionCost
  uint32_t referenceCount = 0;  // triangles in leaves, duplicates of split ones included
  uint32_t spatialSplitCount = 0;
  uint32_t wideNodeCount = 0;
  uint32_t maxStackEntries = 0;  // the most the traversal stack can hold on this tree
};

struct Bvh {
  std::vector<BvhNode> nodes;                      // 4-wide, nodes[0] is the root
  std::vector<BvhCompressedNode> compressedNodes;  // the same, as traversal reads them
  std::vector<BvhTriangle> triangles;              // in leaf order; leaves index into this
  std::vector<BvhBinaryNode> binaryNodes;          // the tree before collapsing; leaves index into
                                                   // `triangles` too
  BvhBuildStats stats;

  bool empty() const { return triangles.empty(); }
  size_t nodeBytes() const { return compressedNodes.size() * sizeof(BvhCompressedNode); }
  size_t triangleBytes() const { return triangles.size() * sizeof(BvhTriangle); }
};

// Builds over triangles given as positions + 3 indices per triangle. BvhTriangle::triangleIndex
// refers to the triangle's position in `indices` / 3. Every triangle is in at least one leaf
// (in exactly one without spatial splits and presplitting), never twice in one; degenerate
// ones are kept (they never report hits).
// Throws guidegraph::Error on out-of-range indices or bad options.
Bvh buildBvh(std::span<const glm::vec3> positions, std::span<const uint32_t> indices,
             const BvhBuildOptions& options = {});
// Builds over all triangles of a scene.
Bvh buildBvh(const Scene& scene, const BvhBuildOptions& options = {});

// ---------------------------------------------------------------------------------------------
// CPU reference traversal. Hits are accepted for tMin < t < tMax.

struct Ray {
  glm::vec3 origin{0.0f};
  glm::vec3 direction{0.0f, 0.0f, 1.0f};  // need not be normalised; t is in its units
  float tMin = 0.0f;
  float tMax = std::numeric_limits<float>::infinity();
};

struct Hit {
  float t = 0.0f;
  // Barycentric weights of v1 and v2 (v0 gets 1 - x - y), as GLSL hit attributes.
  glm::vec2 barycentrics{0.0f};
  uint32_t triangleIndex = 0;  // the original (scene) triangle index
};

// The watertight ray-triangle test (Woop, Benthin, Wald 2013), shared by the BVH traversal and
// brute-force checks so both give bit-identical t for the same triangle. The ray is sheared
// so that it runs along +z from the origin, and the three 2D edge functions of the sheared
// triangle decide the hit: a shared edge gets exactly negated edge functions in its two
// triangles, so a ray through it hits at least one of them (both, when it is exactly on it).
// Both faces are hit; degenerate triangles and rays in the triangle's plane never are.
struct WatertightRay {
  glm::vec3 origin{0.0f};
  int kx = 0, ky = 1, kz = 2;  // the axes permuted so that |direction[kz]| is the largest
  glm::vec3 shear{0.0f};       // direction[kx] / direction[kz], direction[ky] / .., 1 / ..
};
WatertightRay prepareWatertight(const Ray& ray);
std::optional<Hit> intersectTriangle(const Ray& ray, const WatertightRay& sheared,
                                     const BvhTriangle& triangle);
std::optional<Hit> intersectTriangle(const Ray& ray, const BvhTriangle& triangle);

// What traversals did, step by step as the GLSL walk's loop takes them (its BVH_LANE_COUNTERS
// count the same): each step visits an interior node (0) or tests a whole leaf (its triangle
// count).
struct TraversalCounts {
  std::vector<uint32_t> steps;
  uint64_t nodeVisits() const;
  uint64_t triangleTests() const;
};

// Nearest hit along the ray, if any; `counts`, if given, gains what the walk did.
std::optional<Hit> intersectClosest(const Bvh& bvh, const Ray& ray,
                                    TraversalCounts* counts = nullptr);
// True if anything is hit in (tMin, tMax): shadow rays.
bool intersectAny(const Bvh& bvh, const Ray& ray);

}  // namespace guidegraph
