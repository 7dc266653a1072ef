#version 460
// One stepwise EM step per cell on the batch WorldGuideBin gathered (guiding.glsl's
// guidingMixtureStep, the rule MixtureTrain uses per pixel). The batch holds up to WORLD_BATCH
// of the cell's samples that carry light; it stands for all the cell's samples this frame,
// the dark ones included (batchSamples), so the mean weight and pi are per sample. A cell whose
// samples were all dark trains on that: its mean weight decays.
#include "world_guide_cells.glsl"

layout(local_size_x = 64) in;
layout(binding = 0, std430) buffer Cells {
  WorldGuideHeader header;
  WorldCell cells[];
} cells;
layout(binding = 1, std430) readonly buffer Batches { uvec4 b[]; } batches;

void main() {
  uint i = gl_GlobalInvocationID.x;
  if (i >= pc.capacity) return;
  WorldCell c = cells.cells[i];
  if (c.keyAge.x == 0u) return;
  atomicAdd(cells.header.stats.x, 1u);
  uint lit = c.keyAge.z, arrived = c.keyAge.w;
  if (arrived == 0u) return;
  // Every lit one in the batch, or a uniform subset of them; an all-dark frame is one dark
  // sample standing for all of them.
  uint count = max(min(lit, WORLD_BATCH), 1u);
  vec2 x[GUIDING_MAX_SAMPLES];
  float w[GUIDING_MAX_SAMPLES], brdfPdfs[GUIDING_MAX_SAMPLES], sourcePdfs[GUIDING_MAX_SAMPLES];
  for (uint j = 0u; j < GUIDING_MAX_SAMPLES; ++j) {
    uvec4 b = j < min(lit, WORLD_BATCH)
                  ? batches.b[i * WORLD_BATCH + j]
                  : uvec4(0u, 0u, 0u, floatBitsToUint(j < count ? 1.0 : -1.0));
    x[j] = unpackUnorm2x16(b.x);
    w[j] = uintBitsToFloat(b.y);
    brdfPdfs[j] = uintBitsToFloat(b.z);
    sourcePdfs[j] = uintBitsToFloat(b.w);
  }
  float batchSamples = guidingBatchSamples(count, lit, arrived);
  GuidingTraining t = guidingTrainingOf(pc, batchSamples);
  GuidingState lobes[GUIDING_LOBES];
  lobes[0] = GuidingState(c.moments, c.extra);
  guidingMixtureStep(lobes, x, w, brdfPdfs, sourcePdfs, count, t);
  cells.cells[i].moments = lobes[0].moments;
  cells.cells[i].extra = lobes[0].extra;
}
