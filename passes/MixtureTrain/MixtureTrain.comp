#version 460
// One online-EM step per pixel (the paper's training pass) on this frame's VPLs, after the
// trace (mixture_training.glsl says how). A workgroup preloads the VPLs of its tile and an
// apron into shared memory (on GPUs: see MIXTURE_PRELOAD).
#include "common/guiding.glsl"
#include "common/vpl.glsl"

layout(local_size_x = 8, local_size_y = 8) in;

layout(binding = 0, rgba32f) uniform readonly image2D posW;
layout(binding = 1, rgba32f) uniform readonly image2D normW;
layout(binding = 2, rgba16f) uniform readonly image2D baseColor;
layout(binding = 3, rgba16f) uniform readonly image2D specRough;
layout(binding = 4, rgba32f) uniform readonly GUIDING_IMAGE moments;
layout(binding = 5, rgba32f) uniform readonly GUIDING_IMAGE state;
layout(binding = 6, std430) readonly buffer Vpls { Vpl v[]; } vpl;
layout(binding = 7, rgba32f) uniform writeonly GUIDING_IMAGE mixtureMoments;
layout(binding = 8, rgba32f) uniform writeonly GUIDING_IMAGE mixtureState;

// Named as MixtureTrain's parameters, which fill them (ShaderProgram::setConstants).
layout(push_constant) uniform Constants {
  float kMax;          // epochs after which alpha and N stop changing (10)
  uint fixedSamples;   // 0: the adaptive N; otherwise this many VPLs per pixel
  uint neighbours;     // 1: the 5x5 window; 0: own VPL only
  uint allSamples;     // 1: train on guided samples too (the paper's rejected alternative)
  uint emIterations;   // E and M steps per frame on the batch (1: the paper)
  float glossyRoughness;  // below it the material's BRDF is peaked...
  float glossyMaxWeight;  // ...and pi stays below this
  uint rule;              // the schema's choice: 0 the paper's alpha = 0.7^k blend, 1 stepwise EM
  uint interval;          // each tile trains in one frame of this many (1: every frame)...
  float freshEpochs;      // ...but a pixel whose history is younger than this trains every frame
  GUIDING_TRAINING_CONSTANTS  // the stepwise rule's (guiding.glsl)
} pc;

#define MIXTURE_VPLS vpl          // this frame's VPLs...
#define MIXTURE_VPL_SOURCES posW  // ...traced from this frame's pixels
#include "MixtureTrain/mixture_training.glsl"

// The pixel's reprojected lobes; false when one of them is not finite.
bool loadLobes(ivec2 pixel, out GuidingState lobes[GUIDING_LOBES]) {
  bool finite = true;
  for (int j = 0; j < GUIDING_LOBES; ++j) {
    lobes[j] = GuidingState(imageLoad(moments, GUIDING_TEXEL(pixel, j)),
                            imageLoad(state, GUIDING_TEXEL(pixel, j)));
    finite = finite && guidingStateFinite(lobes[j]);
  }
  return finite;
}

void store(ivec2 pixel, GuidingState lobes[GUIDING_LOBES]) {
  for (int j = 0; j < GUIDING_LOBES; ++j) {
    imageStore(mixtureMoments, GUIDING_TEXEL(pixel, j), lobes[j].moments);
    imageStore(mixtureState, GUIDING_TEXEL(pixel, j), lobes[j].extra);
  }
}

// Out of turn: the reprojected state goes on unchanged (none at glass).
void passOn(ivec2 pixel) {
  GuidingState kept[GUIDING_LOBES];
  if (!loadLobes(pixel, kept) || transmitsAt(pixel, imageLoad(specRough, pixel)))
    for (int j = 0; j < GUIDING_LOBES; ++j) kept[j] = guidingInitialState();
  store(pixel, kept);
}

void main() {
  ivec2 size = ivec2(frameData.frameInfo.xy);
  ivec2 pixel = ivec2(gl_GlobalInvocationID.xy);
  uint vplFrame = frameData.frameInfo.z;
  bool turn = tileTrainsThisFrame(vplFrame);
  if (!turn && !(pc.freshEpochs > 0.0)) {  // uniform in the workgroup: before the barrier
    if (all(lessThan(pixel, size))) passOn(pixel);
    return;
  }
#ifdef MIXTURE_PRELOAD
  preload(ivec2(gl_WorkGroupID.xy) * TILE, size);
  barrier();
#endif

  if (any(greaterThanEqual(pixel, size))) return;
  GuidingState lobes[GUIDING_LOBES];
  bool finite = loadLobes(pixel, lobes);
  vec4 position = imageLoad(posW, pixel);
  vec4 sr = imageLoad(specRough, pixel);
  if (position.w == 0.0 || !finite || transmitsAt(pixel, sr)) {
    for (int j = 0; j < GUIDING_LOBES; ++j) lobes[j] = guidingInitialState();
  } else if (turn || guidingEpochs(lobes) < pc.freshEpochs) {
    trainLobes(pixel, pixel, true, vplFrame, size, position, sr, lobes);
  }
  store(pixel, lobes);
}
