#version 460
// Bins the trace's samples into cells: each finds its cell's slot (claiming an empty one for
// a new key by compare-and-swap) and stores its square point in the cell's frame, weight and
// pdfs into the cell's batch. A batch keeps a uniform random subset of the cell's samples that
// carry light (reservoir sampling on their arrival count), not the first to arrive, which
// would always be the pixels whose workgroups run first; dark samples (weight 0) are only
// counted, and WorldGuideTrain weighs the batch by both counts. Samples left out, or with no
// free slot in their probe window, only count (header stats).
#include "world_guide_cells.glsl"

layout(local_size_x = 64) in;
layout(binding = 0, std430) readonly buffer Samples { WorldSample s[]; } samples;
layout(binding = 1, std430) buffer Cells {
  WorldGuideHeader header;
  WorldCell cells[];
} cells;
layout(binding = 2, std430) writeonly buffer Batches { uvec4 b[]; } batches;

void main() {
  uint i = gl_GlobalInvocationID.x;
  if (i >= pc.samples) return;
  // Amortised: a workgroup's samples (about 21 neighbouring pixels' vertices) bin in one frame
  // of sampleInterval, staggered along the image; the cells learn from the rest of the image
  // in the other frames. Whole workgroups skip, so no lane idles beside one that bins.
  if (pc.sampleInterval > 1u && (gl_WorkGroupID.x + pc.frame) % pc.sampleInterval != 0u) return;
  WorldSample s = samples.s[i];
  float sourcePdf = s.directionWeight.w;
  float weight = s.directionWeight.y;
  if (!(sourcePdf > 0.0) || !isFiniteFloat(sourcePdf) || !isFiniteFloat(weight) ||
      !isFiniteVec(s.positionNormal.xyz)) {
    return;
  }
  WorldGuideHeader h = cells.header;
  vec3 normal = unpackDirection(s.positionNormal.w);
  uint bin = worldNormalBin(normal, pc.normalBins);
  vec3 local = transpose(worldCellFrame(bin, pc.normalBins)) * unpackDirection(s.directionWeight.x);
  if (!(local.z > 0.0)) return;  // below the cell's hemisphere: its lobe cannot hold it
  uvec2 key = worldCellKey(s.positionNormal.xyz, bin, h);

  int slot = -1;
  for (uint k = 0u; k < pc.probes && slot < 0; ++k) {
    uint at = (key.y + k) % pc.capacity;
    if (cells.cells[at].keyAge.x == key.x) slot = int(at);
  }
  for (uint k = 0u; k < pc.probes && slot < 0; ++k) {
    uint at = (key.y + k) % pc.capacity;
    uint previous = atomicCompSwap(cells.cells[at].keyAge.x, 0u, key.x);
    if (previous == 0u || previous == key.x) slot = int(at);
  }
  if (slot < 0) {
    atomicAdd(cells.header.stats.y, 1u);
    return;
  }
  cells.cells[slot].keyAge.y = pc.frame;
  atomicAdd(cells.cells[slot].keyAge.w, 1u);
  if (!(weight > 0.0)) {
    atomicAdd(cells.header.stats.w, 1u);
    return;
  }
  uint n = atomicAdd(cells.cells[slot].keyAge.z, 1u);
  if (n >= WORLD_BATCH) {
    // The (n + 1)-th sample replaces a uniformly chosen one with probability WORLD_BATCH /
    // (n + 1). Two replacing the same entry at once leave one of them.
    n = worldHash(i ^ worldHash(pc.frame)) % (n + 1u);
    if (n >= WORLD_BATCH) {
      atomicAdd(cells.header.stats.z, 1u);
      return;
    }
  }
  atomicAdd(cells.header.stats.w, 1u);
  batches.b[uint(slot) * WORLD_BATCH + n] =
      uvec4(packUnorm2x16(hemisphereToSquareEqualArea(local)), floatBitsToUint(weight),
            floatBitsToUint(s.directionWeight.z), floatBitsToUint(sourcePdf));
}
