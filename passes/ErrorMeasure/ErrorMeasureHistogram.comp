#version 460
// One more byte of the median search: histogram the next key byte of the reference
// luminances whose higher bytes equal the prefix selected so far.
#include "error_measure.glsl"

layout(local_size_x = 16, local_size_y = 16) in;
layout(binding = 2, REFERENCE_FORMAT) uniform readonly image2D reference;
SCRATCH_BUFFER(, 1);

layout(push_constant) uniform Constants {
  uint width;
  uint height;
  uint digit;  // 1, 2 or 3: the byte below the prefix's digit bytes
} pc;

shared uint bins[256];

void main() {
  uint local = gl_LocalInvocationIndex;
  bins[local] = 0u;
  barrier();

  ivec2 p = ivec2(gl_GlobalInvocationID.xy);
  if (p.x < int(pc.width) && p.y < int(pc.height)) {
    uint key = floatToOrderedKey(referenceLuminance(imageLoad(reference, p).rgb));
    uint shift = 24u - 8u * pc.digit;
    if ((key >> (shift + 8u)) == scratch.prefix) atomicAdd(bins[(key >> shift) & 255u], 1u);
  }
  barrier();
  if (bins[local] != 0u) atomicAdd(scratch.histogram[pc.digit * 256u + local], bins[local]);
}
