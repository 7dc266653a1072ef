#version 460
// Γ for this frame in one pass, before the trace: last frame's state carried here by
// Reproject's rules (reprojection.glsl), then, in its tile's turn or while its history is
// young, one online-EM step on last frame's VPLs around the texel it came from, by
// MixtureTrain's rules (mixture_training.glsl). Γ is read once and written once per frame, and
// a pixel out of turn costs only its reprojection. The VPLs are the ones MixtureTrain would
// have trained on after last frame's trace, so the trace sees the same information (the state
// trained on frame t - 1's paths) one pass sooner.
#include "common/guiding.glsl"
#include "common/vpl.glsl"

layout(local_size_x = 8, local_size_y = 8) in;

layout(binding = 0, rg32f) uniform readonly image2D mvec;
layout(binding = 1, rgba32f) uniform readonly image2D posW;
layout(binding = 2, rgba32f) uniform readonly image2D normW;
layout(binding = 3, rgba16f) uniform readonly image2D baseColor;
layout(binding = 4, rgba16f) uniform readonly image2D specRough;
layout(binding = 5, rgba32f) uniform readonly image2D prevPosW;
layout(binding = 6, rgba32f) uniform readonly image2D prevNormW;
layout(binding = 7, rgba32f) uniform readonly GUIDING_IMAGE prevMoments;
layout(binding = 8, rgba32f) uniform readonly GUIDING_IMAGE prevState;
layout(binding = 9, std430) readonly buffer PrevVpls { Vpl v[]; } prevVpl;
layout(binding = 10, rgba32f) uniform writeonly GUIDING_IMAGE mixtureMoments;
layout(binding = 11, rgba32f) uniform writeonly GUIDING_IMAGE mixtureState;

// Named as the pass's parameters (Reproject's and MixtureTrain's, one glossyRoughness for
// both), which fill them; historyValid is the pass's.
layout(push_constant) uniform Constants {
  float depthThreshold;     // |plane distance| / view distance above which history is rejected
  float normalThreshold;    // cos of the largest normal change kept
  uint transformStatistics;  // 0: keep the old square coordinates (ablation)
  uint historyValid;         // 0 on the first frame and after a reset
  float viewThreshold;       // cos of the largest view change kept on glossy surfaces
  uint materialCut;          // 1: reject history of another material (normW.w, 0: unknown)
  float kMax;                // epochs after which alpha and N stop changing (10)
  uint fixedSamples;         // 0: the adaptive N; otherwise this many VPLs per pixel
  uint neighbours;           // 1: the window; 0: the centre's VPL only
  uint allSamples;           // 1: train on guided samples too
  uint emIterations;         // E and M steps per frame on the batch (1: the paper)
  float glossyRoughness;     // below it the BRDF is peaked: view-dependent history, pi capped...
  float glossyMaxWeight;     // ...below this
  uint rule;                 // 0 the paper's alpha = 0.7^k blend, 1 stepwise EM
  uint interval;             // each tile trains in one frame of this many (1: every frame)...
  float freshEpochs;         // ...but a pixel whose history is younger than this trains every frame
  GUIDING_TRAINING_CONSTANTS  // the stepwise rule's (guiding.glsl)
} pc;

#include "Reproject/reprojection.glsl"
#define MIXTURE_VPLS prevVpl          // last frame's VPLs...
#define MIXTURE_VPL_SOURCES prevPosW  // ...traced from last frame's pixels
#include "MixtureTrain/mixture_training.glsl"

void store(ivec2 pixel, GuidingState lobes[GUIDING_LOBES]) {
  for (int j = 0; j < GUIDING_LOBES; ++j) {
    imageStore(mixtureMoments, GUIDING_TEXEL(pixel, j), lobes[j].moments);
    imageStore(mixtureState, GUIDING_TEXEL(pixel, j), lobes[j].extra);
  }
}

void main() {
  ivec2 pixel = ivec2(gl_GlobalInvocationID.xy);
  ivec2 size = ivec2(frameData.frameInfo.xy);
  if (any(greaterThanEqual(pixel, size))) return;
  vec4 position = imageLoad(posW, pixel);
  GuidingState lobes[GUIDING_LOBES];
  ivec2 windowTexel;
  reprojectLobes(pixel, size, position, lobes, windowTexel);
  vec4 sr = imageLoad(specRough, pixel);
  if (position.w == 0.0 || transmitsAt(pixel, sr)) {
    for (int j = 0; j < GUIDING_LOBES; ++j) lobes[j] = guidingInitialState();
  } else if (windowTexel.x >= 0) {
    uint vplFrame = frameData.frameInfo.z - 1u;  // the frame whose VPLs train
    if (tileTrainsThisFrame(vplFrame) || guidingEpochs(lobes) < pc.freshEpochs) {
      bool ownVplAtX = imageLoad(prevPosW, windowTexel).xyz == position.xyz;
      trainLobes(pixel, windowTexel, ownVplAtX, vplFrame, size, position, sr, lobes);
    }
  }
  store(pixel, lobes);
}
