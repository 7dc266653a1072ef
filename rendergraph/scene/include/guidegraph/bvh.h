// guidegraph BVH: a binned-SAH bounding volume hierarchy over triangles, built on the CPU and
// laid out for a stack-based traversal in GLSL (no ray tracing extensions needed).
//
// GPU layout (both arrays are std430-compatible, 16-byte aligned structs):
//
//   struct BvhNode {            // 32 bytes
//     vec3 boundsMin;
//     uint leftOrFirst;         // interior: index of the left child; the right child is
//                               //           leftOrFirst + 1 (siblings are adjacent)
//                               // leaf:     index of its first triangle in the triangle array
//     vec3 boundsMax;
//     uint countAndAxis;        // bits 0..29: triangle count (0 for interior nodes)
//                               // bits 30..31: split axis (0 x, 1 y, 2 z) of interior nodes
//   };
//   struct BvhTriangle {        // 48 bytes, triangles reordered so each leaf's are contiguous
//     vec3 v0; uint triangleIndex;   // triangleIndex: the Scene triangle (material, normals..)
//     vec3 v1; uint pad0;
//     vec3 v2; uint pad1;
//   };
//
// Node 0 is the root. A root that is a leaf (tiny scenes) is handled like any other leaf.
// Traversal sketch (closest hit), matching intersectClosest() below (which also tests the
// root's box first, an optional early-out). slab() is the usual slab test returning the entry
// distance, with the far distances scaled by (1 + 2 * gamma(3)) ~ 1 + 3.6e-7 so rounding
// never culls a flat box around an axis-aligned wall:
//
//   uint stack[BVH_STACK_SIZE]; uint sp = 0; uint node = 0;
//   while (true) {
//     if (isLeaf(nodes[node])) {
//       for (i in leaf triangles) intersect, shrink tMax on hit;
//       if (sp == 0) break; node = stack[--sp];
//     } else {
//       uint l = leftOrFirst, r = l + 1; float tl = slab(l), tr = slab(r);   // inf on miss
//       if (tl > tr) { swap(l, r); swap(tl, tr); }
//       if (tl == inf) { if (sp == 0) break; node = stack[--sp]; }
//       else { node = l; if (tr != inf) stack[sp++] = r; }
//     }
//   }
//
// The stack never holds more than Bvh::stats.maxDepth entries; the builder keeps maxDepth at
// or below BvhBuildOptions::maxDepth (default 48) by switching to median splits when needed.
//
// Storage buffers on the target are capped at 128 MiB: nodes and triangles are plain flat
// vectors so callers can split them across several buffers if they ever exceed that
// (Sponza, 187k triangles: ~2.4 MiB of nodes, ~9 MiB of triangles).

#pragma once

#include <cstdint>
#include <glm/glm.hpp>
#include <limits>
#include <optional>
#include <span>
#include <vector>

namespace guidegraph {

struct Scene;

struct BvhNode {
  static constexpr uint32_t kCountMask = (1u << 30) - 1;
  static constexpr uint32_t kAxisShift = 30;

  glm::vec3 boundsMin{0.0f};
  uint32_t leftOrFirst = 0;
  glm::vec3 boundsMax{0.0f};
  uint32_t countAndAxis = 0;

  bool isLeaf() const { return triangleCount() != 0; }
  uint32_t triangleCount() const { return countAndAxis & kCountMask; }
  uint32_t splitAxis() const { return countAndAxis >> kAxisShift; }
};
static_assert(sizeof(BvhNode) == 32, "BvhNode must match its std430 layout");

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
  uint32_t maxLeafTriangles = 4;  // leaves hold 1..maxLeafTriangles triangles
  float traversalCost = 1.0f;     // SAH cost of visiting a node, relative to...
  float intersectionCost = 1.0f;  // ...the cost of one ray-triangle test
  uint32_t maxDepth = 48;         // bounds the traversal stack; leave room for log2(N)
};

struct BvhBuildStats {
  double buildSeconds = 0.0;
  uint32_t nodeCount = 0;
  uint32_t leafCount = 0;
  uint32_t maxDepth = 0;  // root = depth 0
  float sahCost = 0.0f;   // expected cost per ray, in units of intersectionCost
};

struct Bvh {
  std::vector<BvhNode> nodes;          // nodes[0] is the root
  std::vector<BvhTriangle> triangles;  // reordered; leaves index into this
  BvhBuildStats stats;

  bool empty() const { return triangles.empty(); }
  size_t nodeBytes() const { return nodes.size() * sizeof(BvhNode); }
  size_t triangleBytes() const { return triangles.size() * sizeof(BvhTriangle); }
};

// Builds over triangles given as positions + 3 indices per triangle. BvhTriangle::triangleIndex
// refers to the triangle's position in `indices` / 3. Degenerate triangles are kept (they never
// report hits). Throws guidegraph::Error on out-of-range indices or bad options.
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

// Moeller-Trumbore ray-triangle test, shared by the BVH traversal and brute-force checks so
// both give bit-identical t for the same triangle. Not watertight: a ray exactly through a
// shared edge may, rarely, slip between the two triangles.
std::optional<Hit> intersectTriangle(const Ray& ray, const BvhTriangle& triangle);

// Nearest hit along the ray, if any.
std::optional<Hit> intersectClosest(const Bvh& bvh, const Ray& ray);
// True if anything is hit in (tMin, tMax): shadow rays.
bool intersectAny(const Bvh& bvh, const Ray& ray);

}  // namespace guidegraph
