// BVH traversal of the storage-buffer path (rendergraph/scene/include/guidegraph/bvh.h has the
// layout and the CPU reference that this mirrors): 4-wide nodes visited nearest child first,
// and the watertight ray-triangle test of Woop, Benthin and Wald (2013). Included by
// common/scene.glsl after the buffers, Hit and alphaRejects.
#ifndef GUIDEGRAPH_SCENE_BVH_GLSL
#define GUIDEGRAPH_SCENE_BVH_GLSL

#define BVH_STACK_SIZE 96  // kBvhStackSize; the builder makes trees that fit
const uint kBvhEmptyChild = 0xffffffffu;
const uint kBvhLeafCountShift = 28u;
const uint kBvhIndexMask = (1u << 28) - 1u;

// What the traversal needs of a ray, computed once: the slab test's reciprocal direction and
// the watertight test's axis permutation (k.z: the dominant axis) and shear.
struct BvhRay {
  vec3 origin;
  vec3 invDirection;
  uvec3 k;
  vec3 shear;  // direction[k.x] / direction[k.z], direction[k.y] / .., 1 / ..
};

BvhRay bvhPrepareRay(vec3 origin, vec3 direction) {
  BvhRay r;
  r.origin = origin;
  r.invDirection = 1.0 / direction;
  vec3 d = abs(direction);
  uint kz = d.x > d.y ? (d.x > d.z ? 0u : 2u) : (d.y > d.z ? 1u : 2u);
  uint kx = kz == 2u ? 0u : kz + 1u;
  uint ky = kx == 2u ? 0u : kx + 1u;
  // Swapping keeps the winding, as in the CPU reference.
  if (direction[kz] < 0.0) {
    uint s = kx;
    kx = ky;
    ky = s;
  }
  r.k = uvec3(kx, ky, kz);
  float dz = direction[kz];
  r.shear = vec3(direction[kx] / dz, direction[ky] / dz, 1.0 / dz);
  return r;
}

// Returns t (kInfinity on a miss) and the barycentrics of v1 and v2. `precise` keeps the
// compiler from fusing the edge functions into FMAs: a shared edge must give exactly negated
// values in its two triangles, or a ray through it could slip between them.
float bvhIntersectTriangle(BvhRay ray, BvhTriangle tri, float tMax, out vec2 b) {
  b = vec2(0.0);
  precise vec3 a = tri.v0 - ray.origin;
  precise vec3 c1 = tri.v1 - ray.origin;
  precise vec3 c2 = tri.v2 - ray.origin;
  precise float az = a[ray.k.z], bz = c1[ray.k.z], cz = c2[ray.k.z];
  precise float ax = a[ray.k.x] - ray.shear.x * az, ay = a[ray.k.y] - ray.shear.y * az;
  precise float bx = c1[ray.k.x] - ray.shear.x * bz, by = c1[ray.k.y] - ray.shear.y * bz;
  precise float cx = c2[ray.k.x] - ray.shear.x * cz, cy = c2[ray.k.y] - ray.shear.y * cz;
  precise float u = cx * by - cy * bx;
  precise float v = ax * cy - ay * cx;
  precise float w = bx * ay - by * ax;
  if ((u < 0.0 || v < 0.0 || w < 0.0) && (u > 0.0 || v > 0.0 || w > 0.0)) return kInfinity;
  float det = u + v + w;
  // In-plane rays and degenerate triangles never hit (NaN compares false here too).
  if (!(abs(det) > 0.0)) return kInfinity;
  float tScaled = u * (ray.shear.z * az) + v * (ray.shear.z * bz) + w * (ray.shear.z * cz);
  float invDet = 1.0 / det;
  float t = tScaled * invDet;
  if (!(t > 0.0 && t < tMax)) return kInfinity;
  b = vec2(v, w) * invDet;
  return t;
}

void bvhOrder(inout float ta, inout uint ca, inout float tb, inout uint cb) {
  if (tb < ta) {
    float t = ta;
    ta = tb;
    tb = t;
    uint c = ca;
    ca = cb;
    cb = c;
  }
}

#ifdef BVH_LANE_COUNTERS
// How busy the walk keeps a subgroup's lanes (`guidegraph bench`; the including shader enables
// the subgroup vote and arithmetic extensions). Summed over the walks of this invocation:
// x its interior node visits, y its triangle tests (a whole leaf each time one is reached);
// z and w the node steps and triangle tests its subgroup executed while this invocation was
// in the loop: a step at which any active lane visits a node, and the most triangles any
// active lane tests, since lanes in lockstep wait for the slowest. The lane that leaves last
// saw every step, so subgroupMax of z and w is the subgroup's whole cost.
uvec4 bvhLaneCounters = uvec4(0u);
#endif

// Closest hit when anyHit is false; otherwise returns at the first hit (shadow rays).
bool traceScene(vec3 origin, vec3 direction, float tMax, bool anyHit, out Hit hit) {
  hit.t = tMax;
  hit.barycentrics = vec2(0.0);
  hit.triangle = 0xffffffffu;
  BvhRay ray = bvhPrepareRay(origin, direction);
  uint stackChild[BVH_STACK_SIZE];
  float stackT[BVH_STACK_SIZE];
  uint sp = 0u;
  uint current = 0u;  // the root, an interior entry
  while (true) {
#ifdef BVH_LANE_COUNTERS
    uint leafTriangles = current >> kBvhLeafCountShift;
    bvhLaneCounters += uvec4(leafTriangles == 0u ? 1u : 0u, leafTriangles,
                             subgroupAny(leafTriangles == 0u) ? 1u : 0u,
                             subgroupMax(leafTriangles));
#endif
    if ((current >> kBvhLeafCountShift) != 0u) {
      uint first = current & kBvhIndexMask;
      uint end = first + (current >> kBvhLeafCountShift);
      for (uint i = first; i < end; ++i) {
        BvhTriangle tri = bvhTriangle(i);
        vec2 b;
        float t = bvhIntersectTriangle(ray, tri, hit.t, b);
        if (t != kInfinity && !alphaRejects(tri.triangleIndex, b)) {
          hit.t = t;
          hit.barycentrics = b;
          hit.triangle = tri.triangleIndex;
          if (anyHit) return true;
        }
      }
    } else {
      BvhNode n = bvhNode(current);
      // The four child boxes decoded as the CPU reference does: the step times the byte is
      // exact, and rounding the sum to nearest keeps the box around the exact one.
      vec3 step = uintBitsToFloat((uvec3(n.scaleExponents) >> uvec3(0u, 8u, 16u) & 0xffu) << 23);
      const uvec4 bytes = uvec4(0u, 8u, 16u, 24u);
      vec4 minX = n.origin.x + vec4(uvec4(n.quantizedXY.x) >> bytes & 0xffu) * step.x;
      vec4 maxX = n.origin.x + vec4(uvec4(n.quantizedXY.y) >> bytes & 0xffu) * step.x;
      vec4 minY = n.origin.y + vec4(uvec4(n.quantizedXY.z) >> bytes & 0xffu) * step.y;
      vec4 maxY = n.origin.y + vec4(uvec4(n.quantizedXY.w) >> bytes & 0xffu) * step.y;
      vec4 minZ = n.origin.z + vec4(uvec4(n.quantizedZ.x) >> bytes & 0xffu) * step.z;
      vec4 maxZ = n.origin.z + vec4(uvec4(n.quantizedZ.y) >> bytes & 0xffu) * step.z;
      // All four slab tests at once; far distances padded so rounding never culls a flat box
      // around an axis-aligned wall.
      vec4 x0 = (minX - ray.origin.x) * ray.invDirection.x;
      vec4 x1 = (maxX - ray.origin.x) * ray.invDirection.x;
      vec4 y0 = (minY - ray.origin.y) * ray.invDirection.y;
      vec4 y1 = (maxY - ray.origin.y) * ray.invDirection.y;
      vec4 z0 = (minZ - ray.origin.z) * ray.invDirection.z;
      vec4 z1 = (maxZ - ray.origin.z) * ray.invDirection.z;
      vec4 enter = max(max(min(x0, x1), min(y0, y1)), max(min(z0, z1), vec4(0.0)));
      vec4 leave = min(min(max(x0, x1), max(y0, y1)), min(max(z0, z1), vec4(hit.t))) * 1.0000004;
      uvec4 inside = uvec4(lessThanEqual(enter, leave)) & uvec4(notEqual(n.child, uvec4(kBvhEmptyChild)));
      vec4 te = mix(vec4(kInfinity), enter, bvec4(inside));
      uvec4 ch = n.child;
      // Sorting network: ascending entry distance.
      bvhOrder(te.x, ch.x, te.y, ch.y);
      bvhOrder(te.z, ch.z, te.w, ch.w);
      bvhOrder(te.x, ch.x, te.z, ch.z);
      bvhOrder(te.y, ch.y, te.w, ch.w);
      bvhOrder(te.y, ch.y, te.z, ch.z);
      // Far children first, so the nearest of them is popped first.
      if (te.w != kInfinity && sp < BVH_STACK_SIZE) { stackChild[sp] = ch.w; stackT[sp] = te.w; ++sp; }
      if (te.z != kInfinity && sp < BVH_STACK_SIZE) { stackChild[sp] = ch.z; stackT[sp] = te.z; ++sp; }
      if (te.y != kInfinity && sp < BVH_STACK_SIZE) { stackChild[sp] = ch.y; stackT[sp] = te.y; ++sp; }
      if (te.x != kInfinity) {
        current = ch.x;
        continue;
      }
    }
    // Entries that start beyond the closest hit so far cannot hold a closer one.
    while (sp > 0u && stackT[sp - 1u] > hit.t) --sp;
    if (sp == 0u) break;
    --sp;
    current = stackChild[sp];
  }
  return hit.triangle != 0xffffffffu;
}

#endif
