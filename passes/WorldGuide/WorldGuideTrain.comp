#version 460
// One stepwise EM step per cell on the batch WorldGuideBin gathered (guiding.glsl's
// guidingMixtureStep, the rule MixtureTrain uses per pixel).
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
  uint count = min(c.keyAge.z, WORLD_BATCH);
  if (count == 0u) return;
  vec2 x[GUIDING_MAX_SAMPLES];
  float w[GUIDING_MAX_SAMPLES], brdfPdfs[GUIDING_MAX_SAMPLES], sourcePdfs[GUIDING_MAX_SAMPLES];
  for (uint j = 0u; j < GUIDING_MAX_SAMPLES; ++j) {
    uvec4 b = j < count ? batches.b[i * WORLD_BATCH + j] : uvec4(0u, 0u, 0u, floatBitsToUint(-1.0));
    x[j] = unpackUnorm2x16(b.x);
    w[j] = uintBitsToFloat(b.y);
    brdfPdfs[j] = uintBitsToFloat(b.z);
    sourcePdfs[j] = uintBitsToFloat(b.w);
  }
  GuidingTraining t;
  t.stepExponent = pc.stepExponent;
  t.priorStrength = pc.priorStrength;
  t.priorVariance = pc.priorVariance;
  t.fitVariance = pc.fitVariance != 0u;
  t.varianceWeight = pc.varianceWeight != 0u;
  t.outlierClamp = pc.outlierClamp;
  t.lightingTest = pc.lightingTest;
  t.maxWeight = pc.maxWeight;
  t.maxEpochs = pc.maxEpochs;
  GuidingState lobes[GUIDING_LOBES];
  lobes[0] = GuidingState(c.moments, c.extra);
  guidingMixtureStep(lobes, x, w, brdfPdfs, sourcePdfs, count, t);
  cells.cells[i].moments = lobes[0].moments;
  cells.cells[i].extra = lobes[0].extra;
}
