#version 460
// The host's own G-buffer: a plain vertex-buffer raster pipeline, nothing from guidegraph.
layout(set = 0, binding = 0) uniform Camera {
  mat4 viewProjection;
  mat4 previousViewProjection;
  vec4 position;
  vec4 forward;
} camera;

layout(location = 0) in vec4 inPositionMetallic;
layout(location = 1) in vec4 inNormalRoughness;
layout(location = 2) in vec4 inFaceNormalSpecular;
layout(location = 3) in vec4 inBaseColorDoubleSided;
layout(location = 4) in vec4 inEmission;

layout(location = 0) out vec3 outPosition;
layout(location = 1) out vec3 outNormal;
layout(location = 2) flat out vec4 outFaceNormalSpecular;
layout(location = 3) flat out vec4 outBaseColorDoubleSided;
layout(location = 4) flat out vec4 outEmissionMetallic;
layout(location = 5) flat out float outRoughness;
layout(location = 6) out vec4 outClip;
layout(location = 7) out vec4 outPreviousClip;

void main() {
  vec3 p = inPositionMetallic.xyz;
  outPosition = p;
  outNormal = inNormalRoughness.xyz;
  outFaceNormalSpecular = inFaceNormalSpecular;
  outBaseColorDoubleSided = inBaseColorDoubleSided;
  outEmissionMetallic = vec4(inEmission.rgb, inPositionMetallic.w);
  outRoughness = inNormalRoughness.w;
  outClip = camera.viewProjection * vec4(p, 1.0);
  outPreviousClip = camera.previousViewProjection * vec4(p, 1.0);
  gl_Position = outClip;
}
