// The world-space guide (beyond the paper, which guides only the first bounce): a hashed grid
// of cells keyed by position and normal (after Binder et al. 2019, "Massively Parallel Path
// Space Filtering"), each holding the screen-space guide's family, one Gaussian in the
// Shirley-Chiu square of the cell's own hemisphere, mixed with the local BRDF by pi.
//
// Layout of the cells buffer (WorldGuide writes it each frame; GuidedPathTrace reads the last
// frame's through a history edge):
//   WorldGuideHeader, then `capacity` WorldCell.
// A cell's key is a 32-bit fingerprint of (grid cell, normal bin), never 0 (0: empty). Its slot
// is found by linear probing over `probes` slots from a second hash. Lookups scan every probe
// slot (they do not stop at an empty one), so cells can be evicted without breaking chains.
#ifndef GUIDEGRAPH_WORLD_GUIDE_GLSL
#define GUIDEGRAPH_WORLD_GUIDE_GLSL

#include "common/guiding.glsl"
#include "common/math.glsl"

struct WorldGuideHeader {
  uvec4 info;      // capacity, normal bins per cube face side, probes, frame written
  vec4 geometry;   // cell size (world units), its inverse, 0, 0
  uvec4 stats;     // cells in use, samples with no free slot, samples over a full batch,
                   // samples binned
  uvec4 reserved;
};

struct WorldCell {
  uvec4 keyAge;   // key (0: empty), frame last fed a sample, samples this frame with light
                  // (the batch's reservoir count), all samples this frame
  vec4 moments;   // GuidingState.moments
  vec4 extra;     // GuidingState.extra (E[XY], pi, k, mean weight)
};

// Records the trace writes per pixel: the first hit's and the next vertices' sampled
// directions, with what came back along them (WorldGuide bins them into cells).
const uint WORLD_SAMPLES_PER_PIXEL = 4u;
struct WorldSample {
  vec4 positionNormal;   // the vertex; w: its geometric normal (octahedral, 2 x 16 bit)
  vec4 directionWeight;  // x: the sampled direction (octahedral, 2 x 16 bit); y: the training
                         // weight luminance(f cos Li) / pdf; z: the BRDF's pdf of the
                         // direction; w: the pdf it was sampled with (<= 0: no sample)
};

// Samples a cell keeps per frame, a random subset of those it gets that carry light (a weight
// above 0): guidingMixtureStep's batch. The dark ones are only counted: in a dim scene most of
// a cell's samples find nothing, and a subset of all of them would hold almost no light.
const uint WORLD_BATCH = GUIDING_MAX_SAMPLES;

vec2 octEncode(vec3 n) {
  n /= abs(n.x) + abs(n.y) + abs(n.z);
  vec2 p = n.xy;
  if (n.z < 0.0) p = (1.0 - abs(n.yx)) * vec2(n.x >= 0.0 ? 1.0 : -1.0, n.y >= 0.0 ? 1.0 : -1.0);
  return p;
}

vec3 octDecode(vec2 p) {
  vec3 n = vec3(p, 1.0 - abs(p.x) - abs(p.y));
  float t = max(-n.z, 0.0);
  n.xy += vec2(n.x >= 0.0 ? -t : t, n.y >= 0.0 ? -t : t);
  return normalize(n);
}

float packDirection(vec3 d) { return uintBitsToFloat(packSnorm2x16(octEncode(d))); }
vec3 unpackDirection(float packed) { return octDecode(unpackSnorm2x16(floatBitsToUint(packed))); }

// Normal bins: the six cube faces, each split `side` x `side`; a bin's axis is its centre's
// direction, within 55 degrees of any normal in it for side 1 (axis-aligned walls: exactly).
uint worldNormalBin(vec3 n, uint side) {
  vec3 a = abs(n);
  uint axis = a.x >= a.y && a.x >= a.z ? 0u : (a.y >= a.z ? 1u : 2u);
  float major = max(a[axis], 1e-20);
  uint face = 2u * axis + (n[axis] < 0.0 ? 1u : 0u);
  vec2 uv = (axis == 0u ? n.yz : (axis == 1u ? n.zx : n.xy)) / major;
  uvec2 ij = min(uvec2(clamp(uv * 0.5 + 0.5, 0.0, 1.0) * float(side)), uvec2(side - 1u));
  return (face * side + ij.y) * side + ij.x;
}

vec3 worldBinAxis(uint bin, uint side) {
  uint face = bin / (side * side);
  uvec2 ij = uvec2(bin % side, (bin / side) % side);
  vec2 uv = (vec2(ij) + 0.5) / float(side) * 2.0 - 1.0;
  float major = (face & 1u) == 0u ? 1.0 : -1.0;
  uint axis = face / 2u;
  vec3 d = axis == 0u ? vec3(major, uv.x, uv.y)
                      : (axis == 1u ? vec3(uv.y, major, uv.x) : vec3(uv.x, uv.y, major));
  return normalize(d);
}

// A cell's hemisphere frame: that of its bin's axis.
mat3 worldCellFrame(uint bin, uint side) { return hemisphereFrame(worldBinAxis(bin, side)); }

uint worldHash(uint x) {  // a 32-bit integer mix (lowbias32)
  x ^= x >> 16;
  x *= 0x7feb352du;
  x ^= x >> 15;
  x *= 0x846ca68bu;
  x ^= x >> 16;
  return x;
}

// (fingerprint, first slot) of the cell holding position p with normal bin `bin`.
uvec2 worldCellKey(vec3 p, uint bin, WorldGuideHeader h) {
  ivec3 c = ivec3(floor(clamp(p * h.geometry.y, vec3(-1e9), vec3(1e9))));
  uint a = worldHash(uint(c.x) ^ worldHash(uint(c.y) ^ worldHash(uint(c.z) ^ worldHash(bin))));
  uint fingerprint = worldHash(a ^ 0x9e3779b9u) | 1u;  // odd: never the empty key
  return uvec2(fingerprint, a % max(h.info.x, 1u));
}

bool worldGuideValid(WorldGuideHeader h) {
  return h.info.x > 0u && h.info.y > 0u && h.info.z > 0u && h.geometry.x > 0.0 &&
         isFiniteFloat(h.geometry.y);
}

#endif
