// The scene as GpuScene uploads it (rendergraph/scene/src/gpu_scene.cpp mirrors these
// structs), ray tracing (the BVH walk, or VK_KHR_ray_query with SCENE_RAY_QUERY) and surface
// reconstruction. Bindings 20 and up belong to the scene;
// passes use lower ones. Features compile in only where the scene has them (HAS_* defines).
#ifndef GUIDEGRAPH_SCENE_GLSL
#define GUIDEGRAPH_SCENE_GLSL

#include "common/color.glsl"
#include "common/math.glsl"

struct SceneVertex {
  vec3 position;
  float u;
  vec3 normal;
  float v;
  vec4 tangent;  // xyz, w = bitangent sign; all zero without tangents
};

struct Material {
  vec4 baseColor;
  vec4 emission;  // rgb radiance, a = alpha cutoff
  float metallic;
  float roughness;
  float specular;
  float normalScale;
  ivec4 textures;  // atlas layers: base colour, metallic-roughness, normal, emissive (-1: none)
  uvec4 flags;     // x: 1 double-sided, 2 alpha mask; y: base colour sRGB; z: emissive sRGB

  // --- KHR_texture_transform, one per slot of `textures` (see textureUv) ---
  vec4 uvLinear[4];  // row-major 2x2: u' = x u + y v, v' = z u + w v
  vec4 uvOffset[2];  // xy: slot 0 / 2, zw: slot 1 / 3
  // --- glass (KHR_materials_transmission / _ior / _volume) ---
  vec4 absorption;           // rgb: Beer-Lambert coefficients inside, per metre (0: clear)
  float transmission;        // [0, 1]
  float ior;                 // >= 1, or 0: Fresnel is 1 everywhere
  int transmissionTexture;   // atlas layer, R channel (-1: none)
  uint glassPad;
};

const int kBaseColorSlot = 0;
const int kMetallicRoughnessSlot = 1;
const int kNormalSlot = 2;
const int kEmissiveSlot = 3;

// The uv a material's texture in `slot` is sampled at: its KHR_texture_transform applied.
vec2 textureUv(Material m, int slot, vec2 uv) {
  vec4 l = m.uvLinear[slot];
  vec4 o = m.uvOffset[slot >> 1];
  return vec2(dot(l.xy, uv), dot(l.zw, uv)) + ((slot & 1) == 0 ? o.xy : o.zw);
}

// One 4-wide node, guidegraph::BvhCompressedNode (bvh.h): child i's box as byte i of each
// quantized word, in steps of a power of two from the node's lower corner.
struct BvhNode {
  vec3 origin;
  uint scaleExponents;  // the float exponent fields of the steps along x, y, z
  uvec4 child;          // empty (~0u), an interior node's index, or a leaf: count << 28 | first
  uvec4 quantizedXY;    // byte i: child i's lower x, upper x, lower y, upper y
  uvec4 quantizedZ;     // byte i: child i's lower z, upper z
};

struct BvhTriangle {
  vec3 v0;
  uint triangleIndex;
  vec3 v1;
  uint pad0;
  vec3 v2;
  uint pad1;
};

struct EmissiveTriangle {
  uint triangle;
  float area;
  float pad0;
  float pad1;
};

struct PunctualLight {
  vec4 positionType;    // w: 0 point, 1 spot, 2 directional
  vec4 directionRange;  // direction the light shines in, range (0: infinite)
  vec4 intensity;       // rgb
  vec4 cone;            // x cos outer, y cos inner
};


layout(binding = 20, std430) readonly buffer SceneInfoBuffer {
  vec4 sunDirection;       // xyz towards the sun, w cos of the half angle
  vec4 sunRadiance;        // rgb, w solid angle
  vec4 environmentParams;  // intensity, rotation (radians), width, height
  uvec4 counts;            // triangles, emissive triangles, punctual lights, atlas layers
  vec4 sceneBounds;        // centre, radius
  uvec4 addresses[2];      // with SCENE_BUFFER_ADDRESSES: vertices, triangles, nodes, BVH triangles
} sceneInfo;
#ifdef SCENE_BUFFER_ADDRESSES
// Arrays larger than a storage-buffer descriptor may cover (128 MiB on lavapipe) are read
// through buffer device addresses stored in sceneInfo instead.
#extension GL_EXT_buffer_reference : require
#extension GL_EXT_buffer_reference_uvec2 : require
layout(buffer_reference, std430, buffer_reference_align = 16) readonly buffer VertexArray { SceneVertex v[]; };
layout(buffer_reference, std430, buffer_reference_align = 16) readonly buffer TriangleArray { uvec4 t[]; };
SceneVertex sceneVertex(uint i) { return VertexArray(sceneInfo.addresses[0].xy).v[i]; }
uvec4 sceneTriangle(uint i) { return TriangleArray(sceneInfo.addresses[0].zw).t[i]; }
#ifndef SCENE_RAY_QUERY
layout(buffer_reference, std430, buffer_reference_align = 16) readonly buffer BvhNodeArray { BvhNode n[]; };
layout(buffer_reference, std430, buffer_reference_align = 16) readonly buffer BvhTriangleArray { BvhTriangle t[]; };
BvhNode bvhNode(uint i) { return BvhNodeArray(sceneInfo.addresses[1].xy).n[i]; }
BvhTriangle bvhTriangle(uint i) { return BvhTriangleArray(sceneInfo.addresses[1].zw).t[i]; }
#endif
#else
layout(binding = 21, std430) readonly buffer Vertices { SceneVertex v[]; } vertices;
layout(binding = 22, std430) readonly buffer Triangles { uvec4 t[]; } triangles;  // i0 i1 i2 material
SceneVertex sceneVertex(uint i) { return vertices.v[i]; }
uvec4 sceneTriangle(uint i) { return triangles.t[i]; }
#ifndef SCENE_RAY_QUERY
layout(binding = 23, std430) readonly buffer BvhNodes { BvhNode n[]; } bvhNodes;
layout(binding = 24, std430) readonly buffer BvhTriangles { BvhTriangle t[]; } bvhTriangles;
BvhNode bvhNode(uint i) { return bvhNodes.n[i]; }
BvhTriangle bvhTriangle(uint i) { return bvhTriangles.t[i]; }
#endif
#endif
#ifdef SCENE_RAY_QUERY
// The driver's acceleration structures (GpuScene builds them where the device has ray
// queries) replace the BVH's buffers.
#extension GL_EXT_ray_query : require
layout(binding = 33) uniform accelerationStructureEXT sceneAccel;
#endif
layout(binding = 25, std430) readonly buffer Materials { Material m[]; } materials;
#if defined(HAS_TEXTURES) || defined(HAS_ALPHA_MASK) || defined(HAS_NORMAL_MAPS)
layout(binding = 26) uniform sampler2DArray textureAtlas;
#define SCENE_HAS_ATLAS 1
#endif

const float kRayEpsilon = 1e-4;
const float kInfinity = 1.0 / 0.0;

struct Hit {
  float t;
  vec2 barycentrics;  // weights of v1 and v2
  uint triangle;      // scene triangle index
};

vec3 triangleVertex(uint triangle, uint corner) {
  return sceneVertex(sceneTriangle(triangle)[corner]).position;
}

vec2 triangleUv(uint triangle, vec2 b) {
  uvec4 tri = sceneTriangle(triangle);
  SceneVertex a = sceneVertex(tri.x), c1 = sceneVertex(tri.y), c2 = sceneVertex(tri.z);
  return vec2(a.u, a.v) * (1.0 - b.x - b.y) + vec2(c1.u, c1.v) * b.x + vec2(c2.u, c2.v) * b.y;
}

vec4 sampleAtlas(int layer, vec2 uv) {
#ifdef SCENE_HAS_ATLAS
  return textureLod(textureAtlas, vec3(uv, float(layer)), 0.0);
#else
  return vec4(1.0);
#endif
}

// Alpha-masked surfaces are holes wherever base colour alpha is below the cutoff.
bool alphaRejects(uint triangle, vec2 b) {
#ifdef HAS_ALPHA_MASK
  Material m = materials.m[sceneTriangle(triangle).w];
  if ((m.flags.x & 2u) == 0u) return false;
  float alpha = m.baseColor.a;
  if (m.textures.x >= 0) alpha *= sampleAtlas(m.textures.x, textureUv(m, kBaseColorSlot, triangleUv(triangle, b))).a;
  return alpha < m.emission.a;
#else
  return false;
#endif
}

#ifdef SCENE_RAY_QUERY

// Closest hit when anyHit is false; otherwise returns at the first hit (shadow rays). As in the
// BVH walk (scene_bvh.glsl), only hits beyond the origin count (tMin is the least positive
// distance).
// Alpha-masked triangles are candidates the shader accepts or rejects; the geometry is
// opaque, and no candidate is reported, when the scene has no masks.
bool traceScene(vec3 origin, vec3 direction, float tMax, bool anyHit, out Hit hit) {
  hit.t = tMax;
  hit.barycentrics = vec2(0.0);
  hit.triangle = 0xffffffffu;
  uint flags = anyHit ? gl_RayFlagsTerminateOnFirstHitEXT : gl_RayFlagsNoneEXT;
  rayQueryEXT query;
  rayQueryInitializeEXT(query, sceneAccel, flags, 0xffu, origin, 1e-37, direction, tMax);
  while (rayQueryProceedEXT(query)) {
    uint triangle = uint(rayQueryGetIntersectionPrimitiveIndexEXT(query, false));
    if (!alphaRejects(triangle, rayQueryGetIntersectionBarycentricsEXT(query, false))) {
      rayQueryConfirmIntersectionEXT(query);
    }
  }
  if (rayQueryGetIntersectionTypeEXT(query, true) == gl_RayQueryCommittedIntersectionNoneEXT) {
    return false;
  }
  hit.t = rayQueryGetIntersectionTEXT(query, true);
  hit.barycentrics = rayQueryGetIntersectionBarycentricsEXT(query, true);
  hit.triangle = uint(rayQueryGetIntersectionPrimitiveIndexEXT(query, true));
  return true;
}

#else

#include "common/scene_bvh.glsl"

#endif

bool occluded(vec3 origin, vec3 direction, float tMax) {
  Hit hit;
  return traceScene(origin, direction, tMax, true, hit);
}

// Everything shading needs about a surface point.
struct Surface {
  vec3 position;
  vec3 geometricNormal;  // faces the incoming ray
  vec3 shadingNormal;    // on the same side as geometricNormal
  vec2 uv;
  vec3 baseColor;
  float metallic;
  float roughness;
  float specular;
  vec3 emission;
  bool doubleSided;
  bool frontFacing;  // the ray hit the side the winding calls front
  // Glass: the share of the dielectric's transmission, the index of the far side relative to
  // the ray's side (ior entering a front face, 1 / ior leaving through a back face), and the
  // absorption inside the material.
  float transmission;
  float eta;
  vec3 absorption;
};

// The index of refraction beyond the surface over the one on the ray's side: front faces lead
// from air into the material. glTF's ior 0 (Fresnel 1 everywhere) stays 0.
float relativeEta(float ior, bool frontFacing) {
  if (!(ior > 0.0)) return 0.0;
  return frontFacing ? ior : 1.0 / ior;
}

// What survives of the light along a segment of length t that ended at surface s: a segment
// that ends at a back face ran inside that face's material.
vec3 segmentTransmittance(Surface s, float t) {
  if (s.frontFacing || all(equal(s.absorption, vec3(0.0)))) return vec3(1.0);
  return exp(-s.absorption * min(t, 1e30));
}

// Shading data from interpolated vertex attributes (the rasterizer's or a ray hit's).
Surface surfaceFromAttributes(uint triangle, vec3 position, vec3 interpolatedNormal, vec2 uv,
                              vec4 tangent, vec3 rayDirection) {
  Surface s;
  uvec4 tri = sceneTriangle(triangle);
  vec3 p0 = sceneVertex(tri.x).position, p1 = sceneVertex(tri.y).position, p2 = sceneVertex(tri.z).position;
  vec3 ng = normalize(cross(p1 - p0, p2 - p0));
  s.position = position;
  s.frontFacing = dot(ng, rayDirection) < 0.0;
  vec3 n = dot(interpolatedNormal, interpolatedNormal) > 0.0 ? normalize(interpolatedNormal) : ng;
  s.uv = uv;
  Material m = materials.m[tri.w];
  s.baseColor = m.baseColor.rgb;
  s.metallic = m.metallic;
  s.roughness = m.roughness;
  s.specular = m.specular;
  s.emission = m.emission.rgb;
  s.doubleSided = (m.flags.x & 1u) != 0u;
  s.transmission = m.transmission;
  s.eta = relativeEta(m.ior, s.frontFacing);
  s.absorption = m.absorption.rgb;
#ifdef HAS_TEXTURES
  if (m.transmissionTexture >= 0) s.transmission *= sampleAtlas(m.transmissionTexture, uv).r;
  if (m.textures.x >= 0) {
    vec3 c = sampleAtlas(m.textures.x, textureUv(m, kBaseColorSlot, uv)).rgb;
    s.baseColor *= m.flags.y != 0u ? srgbToLinear(c) : c;
  }
  if (m.textures.y >= 0) {
    vec4 mr = sampleAtlas(m.textures.y, textureUv(m, kMetallicRoughnessSlot, uv));
    s.roughness *= mr.g;  // glTF: roughness in G, metallic in B
    s.metallic *= mr.b;
  }
  if (m.textures.w >= 0) {
    vec3 e = sampleAtlas(m.textures.w, textureUv(m, kEmissiveSlot, uv)).rgb;
    s.emission *= m.flags.z != 0u ? srgbToLinear(e) : e;
  }
#endif
#ifdef HAS_NORMAL_MAPS
  if (m.textures.z >= 0 && dot(tangent.xyz, tangent.xyz) > 0.0) {
    vec3 t = normalize(tangent.xyz - n * dot(n, tangent.xyz));
    vec3 b = cross(n, t) * (tangent.w < 0.0 ? -1.0 : 1.0);
    vec3 local = sampleAtlas(m.textures.z, textureUv(m, kNormalSlot, uv)).xyz * 2.0 - 1.0;
    local.xy *= m.normalScale;
    vec3 mapped = t * local.x + b * local.y + n * local.z;
    if (dot(mapped, mapped) > 0.0) n = normalize(mapped);
  }
#endif
  // Both normals face the viewer; a shading normal on the far side is mirrored back so it
  // can never send light through the surface.
  s.geometricNormal = s.frontFacing ? ng : -ng;
  if (dot(n, s.geometricNormal) < 0.0) n = -n;
  s.shadingNormal = n;
  return s;
}

Surface surfaceAt(Hit hit, vec3 rayDirection) {
  uvec4 tri = sceneTriangle(hit.triangle);
  SceneVertex a = sceneVertex(tri.x), c1 = sceneVertex(tri.y), c2 = sceneVertex(tri.z);
  vec3 w = vec3(1.0 - hit.barycentrics.x - hit.barycentrics.y, hit.barycentrics);
  vec3 position = a.position * w.x + c1.position * w.y + c2.position * w.z;
  vec3 normal = a.normal * w.x + c1.normal * w.y + c2.normal * w.z;
  vec2 uv = vec2(a.u, a.v) * w.x + vec2(c1.u, c1.v) * w.y + vec2(c2.u, c2.v) * w.z;
  vec4 tangent = a.tangent * w.x + c1.tangent * w.y + c2.tangent * w.z;
  return surfaceFromAttributes(hit.triangle, position, normal, uv, tangent, rayDirection);
}

// Emission leaving the surface towards the viewer: the back of a one-sided emitter is dark.
vec3 emittedRadiance(Surface s) {
  return (s.frontFacing || s.doubleSided) ? s.emission : vec3(0.0);
}

#endif
