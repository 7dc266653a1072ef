#version 460
// The G-buffer by ray casting: the camera ray through each pixel's centre (with the raster
// pass's jitter) traced like every other ray, and the same channels written as
// GBuffer.frag writes them. Where a CPU rasterizes slowly (lavapipe), tracing the first hit
// costs less; a miss leaves every channel zero, as the raster pass's clear does.
#include "common/frame.glsl"
#include "common/scene.glsl"

layout(local_size_x = 8, local_size_y = 8) in;
layout(binding = 0, rgba32f) uniform writeonly image2D posW;
layout(binding = 1, rgba32f) uniform writeonly image2D normW;
layout(binding = 2, rgba32f) uniform writeonly image2D faceNormalW;
layout(binding = 3, rgba16f) uniform writeonly image2D baseColor;
layout(binding = 4, rgba16f) uniform writeonly image2D specRough;
layout(binding = 5, rgba16f) uniform writeonly image2D emissive;
layout(binding = 6, rg32f) uniform writeonly image2D mvec;
layout(binding = 7, rg32f) uniform writeonly image2D linearZ;

layout(push_constant) uniform Constants { vec2 jitter; } pc;  // NDC units, as GBuffer.vert

vec2 ndcToUv(vec2 ndc) { return vec2(0.5 + 0.5 * ndc.x, 0.5 - 0.5 * ndc.y); }

// View depth where the ray through `pixel` meets the plane of the hit: what the raster
// pass interpolates at the neighbouring pixel, for linearZ's screen-space derivative.
float planeDepth(vec2 pixel, vec3 origin, vec3 planePoint, vec3 planeNormal, float fallback) {
  vec3 d = cameraRayDirection(pixel);
  float facing = dot(d, planeNormal);
  if (abs(facing) < 1e-6) return fallback;
  float t = dot(planePoint - origin, planeNormal) / facing;
  return t > 0.0 ? t * dot(d, frameData.cameraForward.xyz) : fallback;
}

void main() {
  ivec2 pixel = ivec2(gl_GlobalInvocationID.xy);
  ivec2 size = ivec2(frameData.frameInfo.xy);
  if (any(greaterThanEqual(pixel, size))) return;
  // Jitter moves the image by +jitter in NDC (+Y up), so the pixel sees the point -jitter away.
  vec2 centre = vec2(pixel) + 0.5 + vec2(-pc.jitter.x, pc.jitter.y) * 0.5 * vec2(size);
  vec3 origin = frameData.cameraPosition.xyz;
  vec3 direction = cameraRayDirection(centre);
  Hit hit;
  if (!traceScene(origin, direction, kInfinity, false, hit)) {
    imageStore(posW, pixel, vec4(0.0));
    imageStore(normW, pixel, vec4(0.0));
    imageStore(faceNormalW, pixel, vec4(0.0));
    imageStore(baseColor, pixel, vec4(0.0));
    imageStore(specRough, pixel, vec4(0.0));
    imageStore(emissive, pixel, vec4(0.0));
    imageStore(mvec, pixel, vec4(0.0));
    imageStore(linearZ, pixel, vec4(0.0));
    return;
  }
  Surface s = surfaceAt(hit, direction);
  uint material = sceneTriangle(hit.triangle).w;
  imageStore(posW, pixel, vec4(s.position, 1.0));
  imageStore(normW, pixel, vec4(s.shadingNormal, float(material) + 1.0));
  imageStore(faceNormalW, pixel, vec4(s.geometricNormal, 0.0));
  imageStore(baseColor, pixel, vec4(s.baseColor, s.metallic));
  imageStore(specRough, pixel, vec4(s.specular, s.roughness, s.transmission, s.eta));
  imageStore(emissive, pixel, vec4(emittedRadiance(s), 1.0));
  vec4 clip = frameData.viewProjection * vec4(s.position, 1.0);
  vec4 previousClip = frameData.previousViewProjection * vec4(s.position, 1.0);
  imageStore(mvec, pixel, vec4(ndcToUv(previousClip.xy / previousClip.w) - ndcToUv(clip.xy / clip.w), 0.0, 0.0));
  float depth = dot(s.position - origin, frameData.cameraForward.xyz);
  float dx = planeDepth(centre + vec2(1.0, 0.0), origin, s.position, s.geometricNormal, depth) - depth;
  float dy = planeDepth(centre + vec2(0.0, 1.0), origin, s.position, s.geometricNormal, depth) - depth;
  imageStore(linearZ, pixel, vec4(depth, abs(dx) + abs(dy), 0.0, 0.0));
}
